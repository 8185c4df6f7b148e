#include "locotest/engines/mujoco/mj_errors.h"

#include <atomic>
#include <csetjmp>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace locotest::mj {
namespace {

// an error must not return to MuJoCo; the handler jumps back to the guard that made the call, which then throws
thread_local std::jmp_buf* t_jump = nullptr;
thread_local char t_error[1024];
thread_local char t_warning[1024];
// the handler ours replaced: it gets the errors raised outside a guarded call
std::atomic<mjfLogHandler> g_previous{nullptr};

extern "C" void locotest_mujoco_log(const mjLogMessage* msg) {
  const char* text = msg && msg->subject[0] ? msg->subject : "(no message)";
  if (msg && msg->level == mjLOG_ERROR) {
    std::snprintf(t_error, sizeof(t_error), "%s", text);
    if (t_jump) std::longjmp(*t_jump, 1);
    // an error outside a guarded call has no frame of ours to return to
    if (mjfLogHandler prev = g_previous.load()) prev(msg);
    std::fprintf(stderr, "locotest: MuJoCo error outside a guarded call: %s\n", t_error);
    std::abort();
  }
  // warnings are counted in mjData::warning and checked after each step; keep them (and info) off stdout
  if (msg && msg->level == mjLOG_WARNING) std::snprintf(t_warning, sizeof(t_warning), "%s", text);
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
  // MuJoCo 4 routes errors, warnings and info through one log handler (mju_user_error/_warning are deprecated)
  static std::once_flag once;
  std::call_once(once, [] { g_previous.store(mju_setLogHandler(&locotest_mujoco_log)); });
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
