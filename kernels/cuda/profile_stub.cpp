// Linked in CPU-only builds in place of kernels/cuda/profile.cu: there are no kernels to time, so
// start() throws "[profile] has no CUDA build"; phase scopes still nest (the trainer names its steps
// either way).
#include "base/check.h"
#include "kernels/cuda/profile.h"

namespace sb::cuda::profile {

bool g_on = false;

namespace {
thread_local const char* t_phase = "other";
}

void start() { SB_FAIL("[profile] has no CUDA build"); }
void stop() {}
std::vector<Row> collect() { return {}; }
void on_launch(const char*, const char*) {}
ProfilePhase::ProfilePhase(const char* name) : outer_(t_phase) { t_phase = name; }
ProfilePhase::~ProfilePhase() { t_phase = outer_; }
const char* current_phase() { return t_phase; }

}  // namespace sb::cuda::profile
