// A physics engine as the controller sees it. Only locotest, Eigen and standard types appear here.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "locotest/core/character_model.h"
#include "locotest/core/contact.h"
#include "locotest/core/joint_drive_target.h"
#include "locotest/core/terrain.h"
#include "locotest/engine/options.h"

namespace locotest {

/// Thrown when the state stops being finite or a body moves faster than the blow-up speed.
class SimulationDiverged : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct EngineInfo {
  std::string name;       ///< registry key, e.g. "ode-quick"
  std::string library;    ///< e.g. "ODE 0.16.2"
  std::string solver;     ///< e.g. "dWorldQuickStep (PGS)"
  std::string precision;  ///< "double"
};

/// Everything a World asks of a physics engine. One instance holds one engine world; it may hold
/// several characters, each addressed by the id add_character returned.
class Engine {
 public:
  virtual ~Engine() = default;
  virtual const EngineInfo& info() const = 0;
  /// The options in force, defaults included.
  virtual OptionMap options() const = 0;

  /// Builds the character's bodies, shapes and joints in the identity pose, then moves it to `pose`.
  /// @returns the character id (0, 1, ... in order of addition).
  virtual int add_character(const CharacterModel& model, const std::vector<BodyState>& pose) = 0;
  /// Holds the root body of a character fixed in the world (or frees it again).
  virtual void fix_root(int character, bool fixed) = 0;

  virtual void set_bodies(int character, const BodyState* in) = 0;
  /// Writes n_bodies states in the character's body order.
  virtual void read_bodies(int character, BodyState* out) const = 0;

  /// Joint torques for the next step only, world frame: +tau on the parent, -tau on the child.
  virtual void add_joint_torques(int character, const Vec3* tau) = 0;
  /// What the engine's own implicit joint drive is (docs/engines.md), or "" when it has none.
  virtual std::string joint_drive() const { return ""; }
  /// Drives of every joint (n_joints entries, joint order) for the next step only: the engine's implicit PD.
  /// @throws std::invalid_argument when the engine has no implicit drive (joint_drive() is empty), naming what
  ///         it lacks
  virtual void set_joint_drives(int character, const JointDrive* drives) {
    (void)character, (void)drives;
    throw std::invalid_argument("engine '" + info().name + "' has no implicit joint drive (pd=\"engine\")");
  }
  /// A force at the body's CM and a torque, world frame, for the next step only.
  virtual void add_body_wrench(int character, int body, const Vec3& force, const Vec3& torque) = 0;

  /// Advances one fixed step of dt seconds, then makes the contacts of that step readable.
  virtual void step(double dt) = 0;
  /// Contacts of the last step on one character: points and the force of the ground or the terrain on each body.
  virtual const std::vector<Contact>& contacts(int character) const = 0;

  /// Static terrain (core/terrain.h): the ground plane at terrain.ground_height, the boxes and the half-spaces,
  /// every piece with the ground's surface (friction, restitution, softness of the character file's "ground",
  /// as the ground plane has them). Character shapes collide with every piece as with the ground, and contacts()
  /// reports those contacts as ground contacts. The World calls this before the engine world's first
  /// add_character, for a terrain that is not empty() (a later call, still before any character, replaces the
  /// terrain, and may pass the empty one). An adapter that cannot build terrain keeps this default, which refuses.
  /// @throws std::invalid_argument when the engine cannot build terrain
  virtual void set_terrain(const Terrain& terrain) {
    (void)terrain;
    throw std::invalid_argument("engine '" + info().name +
                                "' cannot build terrain (its adapter does not implement Engine::set_terrain)");
  }

  /// Mass and principal moments of inertia of each body as the engine holds them, so a test can check that
  /// every engine builds the same character. @returns false if the engine cannot report them.
  virtual bool read_mass_properties(int character, double* mass, Vec3* inertia) const {
    (void)character, (void)mass, (void)inertia;
    return false;
  }
  /// Degrees of freedom of the character as the engine built it (6 for the free root plus each joint's),
  /// or -1 if the engine cannot tell.
  virtual int degrees_of_freedom(int character) const {
    (void)character;
    return -1;
  }
};

/// An adapter's record of character `c` (its own per-character bookkeeping), checked: every adapter's at().
/// @throws std::out_of_range naming the id and how many characters the engine world holds
template <class T>
const T& character_record(const std::vector<T>& records, int c) {
  if (c < 0 || size_t(c) >= records.size())
    throw std::out_of_range("character id " + std::to_string(c) + " is out of range: this engine world holds " +
                            std::to_string(records.size()));
  return records[size_t(c)];
}
template <class T>
T& character_record(std::vector<T>& records, int c) {
  return const_cast<T&>(character_record(static_cast<const std::vector<T>&>(records), c));
}

/// Makes one engine world with these options (checked against the engine's declared options).
using EngineFactory = std::function<std::unique_ptr<Engine>(const OptionMap& options)>;

}  // namespace locotest
