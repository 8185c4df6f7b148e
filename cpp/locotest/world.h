// A World owns one engine, its characters, their controllers and recorders, and the stepping loop.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "locotest/actuation.h"
#include "locotest/character_data.h"
#include "locotest/core/character_model.h"
#include "locotest/controller/pd_mode.h"
#include "locotest/engine/engine.h"
#include "locotest/engine/registry.h"
#include "locotest/recording.h"
#include "locotest/step_pool.h"

namespace locotest {

class WalkController;
struct CompiledStyle;
struct ControllerSpec;

/// One character of a World: what it is and how its stepping goes (CharacterData), and what drives it
/// (Actuation).
struct CharacterSlot {
  CharacterData data;
  Actuation actuation;
  uint64_t controller_serial = 0;  ///< counts set_controller calls (stale controller handles)
};

/// A second thread (or a re-entrant call) used a World while another call was still using it.
class WorldBusy : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The most threads a World or step_worlds accepts (the 0 default means every core).
constexpr int kMaxThreads = 256;
/// The most physics steps one step(), run() or push duration may span (about 16 years at dt = 0.5 ms).
constexpr double kMaxSteps = 1e12;
/// The fewest steps each character of a crowd in its own engines takes in a row between interrupt checks.
constexpr long kCrowdBlock = 16;
/// The largest magnitude of a joint torque (N m), push force (N) or push torque (N m) a World accepts.
constexpr double kMaxLoad = 1e9;
/// A joint torque beyond this (N m) after every source is summed ends the step as a divergence.
constexpr double kMaxTorqueApplied = 1e12;

/// How a World lays out its characters and threads.
struct WorldLayout {
  /// false (default): every character gets an engine world of its own, so characters never interact
  /// and step in parallel; true: all characters share one engine world (one solver, one step).
  bool shared = false;
  /// threads used to step independent characters (0 = every core); results do not depend on it
  int threads = 0;
};

/// Threading: a World is used by one thread at a time. Its methods are not synchronised themselves; a caller
/// that may share a World across threads holds a World::Use for the duration of each call (the Python bindings
/// take one for every call, and step_worlds one per world), so that a second concurrent call fails with
/// WorldBusy instead of racing. Recordings may be read from any thread at any time (read_recording).
class World {
 public:
  /// The use of the world by one call, for as long as it lives; one atomic exchange, no lock.
  /// @throws WorldBusy ("World is busy stepping ...") while another Use is alive
  class Use {
   public:
    Use(const World& w, const char* activity);
    ~Use();
    Use(const Use&) = delete;
    Use& operator=(const Use&) = delete;

   private:
    const World& w_;
  };

  /// @throws std::invalid_argument for an unknown engine, a bad dt or a bad option
  World(const std::string& engine, double dt, const OptionMap& options = {}, const WorldLayout& layout = {});
  ~World();

  const std::string& engine_name() const { return engine_name_; }
  const EngineInfo& engine_info() const { return engines_.front()->info(); }
  /// What the engine's own implicit joint drive is (hold_pose's pd "engine"), "" when it has none.
  std::string joint_drive() const { return engines_.front()->joint_drive(); }
  const EngineDescription& engine_description() const { return *description_; }
  OptionMap options() const { return engines_.front()->options(); }
  bool shared() const { return layout_.shared; }
  int threads() const { return wanted_threads_; }
  double dt() const { return dt_; }
  double time() const { return time_; }
  long steps_taken() const { return steps_; }

  /// Static terrain beside the flat ground (core/terrain.h), for every engine world of this World. Allowed only
  /// before the first character; a second call replaces the first.
  /// @throws std::invalid_argument for bad terrain (Terrain::validate), once a character exists, or when the
  /// engine cannot build terrain
  void set_terrain(const Terrain& terrain);
  const Terrain& terrain() const { return terrain_; }

  /// Back to time 0: fresh engine worlds holding the same characters, in the same start poses, with the
  /// controllers they were last given (the spawn log). Pushes, fixed roots, held poses, constant torques and
  /// torque captures end; settings (max_speed, fall_height) and the terrain stay. Recordings taken before stay
  /// readable with the frames they had and are written no more; controller handles taken before are stale.
  /// A world left unusable by a failure is usable again.
  void reset();
  /// The pushes given since the start (or the last reset), in order.
  const std::vector<PushRecord>& pushes() const { return pushes_; }
  /// The pushes recording r has seen (a copy, taken under the recordings mutex: any thread, any time).
  std::vector<PushRecord> recording_pushes(int r) const;

  /// Adds a character. With `position` the pose is moved so that the root CM is there.
  /// `use_start_state` picks the character file's start state when it has one, else the identity pose.
  /// `offset` then translates the whole pose (e.g. to place many characters apart).
  /// @throws std::invalid_argument when the pose overlaps the terrain (deeper than terrain_tolerance)
  int add_character(const CharacterModel& model, const std::optional<Vec3>& position, double heading,
                    bool use_start_state, const Vec3& offset = Vec3::Zero());
  /// Gives character c a WalkController for this style. The style is compiled once per character model and
  /// style (by the fingerprints of the texts they were parsed from) and shared by every character using it.
  void set_controller(int c, const ControllerSpec& spec);
  /// The PD mode of character c's controller, kept for the controllers it is given later and over reset()
  /// (docs/controller.md#pd-modes). @throws std::invalid_argument for pd="engine" on an engine without an
  /// implicit joint drive, naming the engine
  void set_pd_mode(int c, PdMode mode);
  PdMode pd_mode(int c) const;
  WalkController* controller(int c);
  /// Counts the controllers character c has been given: a controller handle taken at one count is stale at
  /// the next.
  uint64_t controller_serial(int c) const;
  size_t n_characters() const { return chars_.size(); }
  /// @throws std::out_of_range naming the handle and the valid range when `c` is not a character of this world
  const CharacterData& character(int c) const;

  void fix_root(int c, bool fixed);
  /// Holds every joint towards a target rotation (identity if `targets` is empty) with a PD whose
  /// gains follow the inertia the joint carries: kp = I w^2, kd = 2 zeta I w per child-frame axis, where I is
  /// the diagonal of the subtree's inertia tensor about the joint in the identity pose, w the natural frequency (rad/s), zeta the damping ratio;
  /// kd is capped at 0.25 I_body / dt (I_body: the smaller own inertia of parent and child) to stay stable.
  /// pd "explicit" adds that PD torque each step; pd "engine" hands the same targets and gains to the engine's
  /// own implicit drive (Engine::set_joint_drives) each step instead, with kd not capped (the cap is the
  /// explicit PD's stability rule).
  /// @throws std::invalid_argument for another pd, or pd "engine" on an engine without an implicit drive
  void hold_pose(int c, double frequency, double damping_ratio, const std::vector<Quat>& targets,
                 const std::string& pd = "explicit");
  void release_pose(int c);
  void set_joint_torques(int c, const std::vector<Vec3>& tau);  // constant, world frame; empty clears
  void set_state(int c, const std::vector<BodyState>& bodies);
  void push(int c, int body, const Vec3& force, const Vec3& torque, double duration);
  /// Records the joint torques applied in each of the next `steps` steps (capacity reserved now).
  void capture_torques(int c, long steps);
  const std::vector<Vec3>& captured_torques(int c) const;
  /// Applies these torques (steps x joints, in order) instead of the character's own; zeros after the end.
  void replay_torques(int c, std::vector<Vec3> torques);

  /// Advances n steps. `interrupt` is called every `every` steps (Ctrl-C, progress); it may throw.
  /// @throws SimulationDiverged when a state becomes non-finite or a body exceeds max_speed.
  void step(long n, const std::function<void()>& interrupt = {}, long every = 2000);
  /// Like step, on the calling thread only (for batches of worlds stepped on threads of their own).
  void step_on_this_thread(long n);
  /// Runs for a duration; with stop_on_fall, stops at the step where any character has fallen.
  /// @returns the number of steps taken
  long run(double seconds, bool stop_on_fall, const std::function<void()>& interrupt = {}, long every = 2000);

  /// Contacts of the last step on character c (the ones its controller sees at the next step).
  const std::vector<Contact>& contacts(int c) const { return character(c).engine->contacts(character(c).engine_id); }

  bool engine_mass_properties(int c, std::vector<double>* mass, std::vector<Vec3>* inertia) const;
  int degrees_of_freedom(int c) const { return character(c).engine->degrees_of_freedom(character(c).engine_id); }

  bool fallen(int c) const { return character(c).fall_time >= 0; }
  double fall_time(int c) const { return character(c).fall_time; }

  /// @throws std::invalid_argument for hz outside (0, 1/dt]
  int record(int c, double hz);
  Recording& recording(int r);
  void stop_recording(int r);
  /// Calls `read` with recording r and the number of its complete frames, from any thread, at any time: a
  /// consistent snapshot of the frames written so far (the stepping thread appends into reserved buffers and
  /// publishes each frame once written). It takes no Use, so it never makes another call on the world fail.
  /// @throws std::out_of_range for a handle that is not a recording of this world
  void read_recording(int r, const std::function<void(const Recording&, size_t frames)>& read) const;

  /// The blow-up speed (m/s); @throws std::invalid_argument unless finite and > 0
  void set_max_speed(double v);
  double get_max_speed() const { return max_speed; }
  /// The fall height (m); @throws std::invalid_argument unless finite
  void set_fall_height(double h);
  double get_fall_height() const { return fall_height; }

  /// FNV-1a over the raw bytes of every body state, in character and body order.
  uint64_t state_hash() const;
  /// Throws if a previous failure left the world unusable.
  void check_usable() const;

  double max_speed = 100.0;     ///< a body faster than this (m/s) is a blow-up
  double fall_height = 0.35;    ///< a root CM below this height (m) above the terrain under it is a fall
  /// how deep (m) a new character's start pose may reach into the terrain (the ground plane included)
  static constexpr double terrain_tolerance = 0.005;

 private:
  CharacterSlot& slot(int c);  // character(c), to change
  /// One step of a shared engine world: every controller, one engine step, every character's bookkeeping.
  void shared_step();
  /// Characters in engine worlds of their own take m steps each in a row (their data stays in cache; threads
  /// need no barrier per step); bit-identical to lockstep. @returns steps taken (fewer only at a fall)
  long advance_block(long m, bool pooled, bool stop_on_fall);
  /// m steps of the world: blocks where characters cannot interact, lockstep in a shared world and when
  /// stop_on_fall must stop several characters at the very step of the first fall. @returns steps taken
  long advance(long m, bool pooled, bool stop_on_fall);
  /// n steps in blocks of `every` (interrupt after each), recordings reserved first. @returns steps taken
  long advance_in_blocks(long n, bool pooled, bool stop_on_fall, const std::function<void()>& interrupt, long every);
  /// Character i's steps first+1 .. first+m; stops at its first failure.
  void advance_character(int i, long first, long m);
  /// Throws the failure of the earliest step (ties: the first character), if any, and poisons the world.
  void raise_failures();
  void control(CharacterSlot& s);
  void after_step(CharacterSlot& s, int index, long step);
  void reserve_recordings(long steps);
  std::string recording_range(int r) const;
  /// The activity of the Use alive now (nullptr: none); see Use.
  mutable std::atomic<const char*> activity_{nullptr};

  std::string engine_name_;
  std::shared_ptr<const EngineDescription> description_;  // kept: the engine may be unregistered meanwhile
  double dt_;
  OptionMap engine_options_;
  WorldLayout layout_;
  std::vector<std::unique_ptr<Engine>> engines_;  // one per character, or one shared
  bool first_engine_used_ = false;
  std::unique_ptr<StepPool> pool_;  // made at the first step that needs it, for min(threads, characters)
  int wanted_threads_ = 1;
  long interrupt_block_ = 16;  // steps between interrupt checks, grown towards `every` while steps are fast
  std::function<void(int)> step_task_;  // one character's steps of the current block (independent engines)
  long block_first_ = 0, block_length_ = 0;
  bool block_stop_on_fall_ = false;
  std::vector<CharacterSlot> chars_;
  /// what reset() rebuilds each character from: its model and start, and the last controller it was given
  struct Spawn {
    CharacterModel model;
    std::optional<Vec3> position;
    double heading = 0;
    bool use_start_state = true;
    Vec3 offset = Vec3::Zero();
    std::shared_ptr<const ControllerSpec> controller;
    PdMode pd = PdMode::kExplicit;
  };
  std::vector<Spawn> spawns_;
  std::vector<PushRecord> pushes_;
  Terrain terrain_;
  std::map<std::pair<uint64_t, uint64_t>, std::shared_ptr<const CompiledStyle>> styles_;  // by model, style fingerprint
  std::vector<std::unique_ptr<Recording>> recordings_;  // stable addresses: a snapshot reader holds one
  mutable std::mutex recordings_mutex_;  // record() appending against a reader's look-up; never taken per step
  std::vector<bool> recording_active_;
  double time_ = 0;
  long steps_ = 0;
  std::string poisoned_;
};

/// Steps independent worlds n steps each on up to `threads` threads (0 = every core); the result of each
/// world is bit-identical to stepping it alone. The first failure (in world order) is rethrown.
/// Each world is held (World::Use) for the call: a World given twice is an std::invalid_argument, one busy
/// elsewhere a WorldBusy. `interrupt` is called on the calling thread every `every` steps (Ctrl-C); it may throw,
/// leaving every world at a completed step.
void step_worlds(const std::vector<World*>& worlds, long n, int threads, const std::function<void()>& interrupt = {},
                 long every = 2000);

}  // namespace locotest
