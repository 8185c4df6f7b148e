// Recordings of a character, sampled at a fixed rate while the World steps.
#pragma once

#include <atomic>
#include <cstddef>
#include <string>
#include <vector>

#include "locotest/character_data.h"

namespace locotest {

class WalkController;

/// A push given through World::push, as the World and each recording of the character keep it.
struct PushRecord {
  int character = 0;
  int body = 0;
  std::string body_name;
  Vec3 force = Vec3::Zero();   ///< N, world frame
  Vec3 torque = Vec3::Zero();  ///< N m, world frame
  double start = 0;            ///< simulated time of the push's first step (s)
  double duration = 0;         ///< s, as asked
};

/// One recording of a character, sampled at a fixed rate. Frames are appended into buffers reserved
/// ahead of each run, so the stepping loop does not allocate.
struct Recording {
  int character = 0;
  double hz = 30;
  size_t n_bodies = 0;
  double next_time = 0;
  std::vector<double> time;           // (frames,)
  std::vector<double> com_world;      // (frames, bodies, 3)
  std::vector<double> com_root;       // (frames, bodies, 3), pelvis position and heading frame
  std::vector<double> orientation;    // (frames, bodies, 4) wxyz
  std::vector<double> root_position;  // (frames, 3)
  std::vector<double> root_orientation;  // (frames, 4) wxyz
  std::vector<double> heading;        // (frames,)
  std::vector<int> stance;            // (frames,) 0 left, 1 right, -1 no controller
  std::vector<double> phase;          // (frames,)
  std::vector<int> cycle;             // (frames,)
  std::vector<double> grf;            // (frames, 2, 3): ground force on left foot+toes, right foot+toes, of the
                                      // frame's physics step
  std::vector<double> grf_mean;       // (frames, 2, 3): the same, averaged over the physics steps since the
                                      // previous frame (this frame's included; the first frame: its own step's)
  std::vector<double> joint_angles;   // (frames, joints, 3): joint coordinates (joint_coordinates.h)
  size_t n_joints = 0;
  /// the pushes on the character while recorded, those under way when it started included; written and read
  /// under the World's recordings mutex (World::recording_pushes), never in the stepping loop
  std::vector<PushRecord> pushes;
  size_t frames() const { return time.size(); }
  /// Makes room for `extra` more frames (every buffer at once). When the buffers must move it first closes the
  /// recording to snapshot readers and waits until none is inside; called by the World's owner thread only.
  void reserve(size_t extra);
  size_t capacity_frames = 0;  ///< frames every buffer holds without reallocating
  /// the feet's ground forces summed over the physics steps since the last frame, and how many (add_step)
  Vec3 grf_sum[2] = {Vec3::Zero(), Vec3::Zero()};
  long grf_steps = 0;

  // Reading from any thread at any time (World::read_recording), with no lock on the stepping path: the owner
  // thread stores `published` after each complete frame; a reader enters (`readers`), checks that the buffers
  // are not being moved (`open`) and copies the first `published` frames. Writes past them go to reserved
  // capacity, which a reader never touches.
  std::atomic<size_t> published{0};
  std::atomic<bool> open{true};
  mutable std::atomic<int> readers{0};
  Recording() = default;
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;
};

/// Each foot's ground force (toes included) in character `ch`'s last physics step, summed over its contacts:
/// out[0] left, out[1] right (N, world frame).
void foot_forces(const CharacterData& ch, Vec3 out[2]);

/// Adds one physics step's foot forces (foot_forces) to r's sum over the steps since its last frame; called by
/// the World after every step while r records, before `sample`. Allocates nothing.
void add_step(Recording& r, const Vec3 f[2]);

/// Appends one frame of character `ch` at `time` to r (its grf_mean from the steps add_step summed since the
/// last frame, which it then clears) and moves r's next sampling time on by 1 / hz.
/// @param controller the character's controller (stance, phase, cycle), or nullptr
void sample(Recording& r, const CharacterData& ch, const WalkController* controller, double time);

}  // namespace locotest
