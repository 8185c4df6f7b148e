// Replays one recorded instant of the original controller (a golden file) through WalkController.
#pragma once

#include <string>

#include "locotest/controller/controller_spec.h"
#include "locotest/core/character_model.h"

namespace locotest {

/// Puts a WalkController into the internal state a golden file records (stance, phase, step index,
/// state duration, swing start P0, swing height curve, requests, the low-level desired velocities and
/// heading, the stale stance-hip strength, the previous post-step's H / COM / d / v and the previously
/// applied torques), feeds it the file's `state_before` bodies and contacts, runs one compute() and
/// returns every intermediate quantity as JSON text in the golden file's own layout: `contact_summary`,
/// `behaviour_plan`, `targets`, `ik`, `pd`, `torque_stages` (01..09), `applied_per_body`, plus
/// `body_masses` (the character's masses, to check the character file against the recording).
/// Bodies, joints and contacts are matched by name, so the character's body order does not matter.
/// @throws std::invalid_argument if the golden text is not valid JSON, lacks a field, or names a body
///         or joint the character does not have
std::string evaluate_controller_instant(const CharacterModel& model, const ControllerSpec& spec,
                                        const std::string& golden_json);

}  // namespace locotest
