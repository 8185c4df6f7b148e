#include "locotest/engines/mujoco/mj_errors.h"

#include <csetjmp>
#include <cstdio>
#include <cstdlib>

namespace locotest::mj {
namespace {

// mju_user_error must not return; the handler jumps back to the guard that made the call, which then throws.
thread_local std::jmp_buf* t_jump = nullptr;
thread_local char t_error[1024];
thread_local char t_warning[1024];

extern "C" void locotest_mujoco_error(const char* msg) {
  std::snprintf(t_error, sizeof(t_error), "%s", msg ? msg : "(no message)");
  if (t_jump) std::longjmp(*t_jump, 1);
  // an error outside a guarded call has no frame of ours to return to
  std::fprintf(stderr, "locotest: MuJoCo error outside a guarded call: %s\n", t_error);
  std::abort();
}

// warnings are counted in mjData::warning and checked after each step; keep them off stdout
extern "C" void locotest_mujoco_warning(const char* msg) {
  std::snprintf(t_warning, sizeof(t_warning), "%s", msg ? msg : "");
}

struct MjCall {
  const mjModel* m;
  mjData* d;
};
void call_step(void* a) { mj_step(static_cast<MjCall*>(a)->m, static_cast<MjCall*>(a)->d); }
void call_forward(void* a) { mj_forward(static_cast<MjCall*>(a)->m, static_cast<MjCall*>(a)->d); }
void call_refresh(void* a) {
  auto* c = static_cast<MjCall*>(a);
  mj_kinematics(c->m, c->d);
  mj_comPos(c->m, c->d);
  mj_comVel(c->m, c->d);
}
struct CompileCall {
  mjSpec* spec;
  mjModel* model;
};
void call_compile(void* a) {
  auto* c = static_cast<CompileCall*>(a);
  c->model = mj_compile(c->spec, nullptr);
}
struct MakeDataCall {
  const mjModel* m;
  mjData* d;
};
void call_make_data(void* a) {
  auto* c = static_cast<MakeDataCall*>(a);
  c->d = mj_makeData(c->m);
}

}  // namespace

void install_handlers() {
  if (mju_user_error != &locotest_mujoco_error) mju_user_error = &locotest_mujoco_error;
  if (mju_user_warning != &locotest_mujoco_warning) mju_user_warning = &locotest_mujoco_warning;
}

bool guarded(void (*fn)(void*), void* arg) {
  install_handlers();
  std::jmp_buf here;
  std::jmp_buf* outer = t_jump;
  t_jump = &here;
  if (setjmp(here) != 0) {
    t_jump = outer;
    return false;
  }
  fn(arg);
  t_jump = outer;
  return true;
}

const char* last_error() { return t_error; }
const char* last_warning() { return t_warning; }

bool guarded_step(const mjModel* m, mjData* d) {
  MjCall call{m, d};
  return guarded(&call_step, &call);
}

bool guarded_forward(const mjModel* m, mjData* d) {
  MjCall call{m, d};
  return guarded(&call_forward, &call);
}

bool guarded_refresh(const mjModel* m, mjData* d) {
  MjCall call{m, d};
  return guarded(&call_refresh, &call);
}

bool guarded_compile(mjSpec* spec, mjModel** out) {
  CompileCall call{spec, nullptr};
  const bool ok = guarded(&call_compile, &call);
  *out = call.model;
  return ok;
}

bool guarded_make_data(const mjModel* m, mjData** out) {
  MakeDataCall call{m, nullptr};
  const bool ok = guarded(&call_make_data, &call);
  *out = call.d;
  return ok;
}

}  // namespace locotest::mj
