// Plain double-precision FK over the kept joints (parents precede children, so one pass suffices).
// Checked by tests/io/test_fk_contacts.cpp.
#include "io/fk.h"

#include "kernels/check.h"

namespace sb::io {

FkResult forward_kinematics(const Skeleton& sk, const Motion& m) {
  const int J = sk.num_joints();
  SB_CHECK(m.rotations.size() == static_cast<size_t>(m.frames) * J &&
               m.root_positions.size() == static_cast<size_t>(m.frames),
           "[fk] motion holds {} rotations / {} root positions for {} frames x {} joints", m.rotations.size(),
           m.root_positions.size(), m.frames, J);
  FkResult r;
  r.frames = m.frames;
  r.joints = J;
  r.positions.resize(static_cast<size_t>(m.frames) * J);
  r.globals.resize(static_cast<size_t>(m.frames) * J);
  for (int t = 0; t < m.frames; ++t) {
    const size_t b = static_cast<size_t>(t) * J;
    r.globals[b] = m.rotations[b];
    r.positions[b] = m.root_positions[t];
    for (int j = 1; j < J; ++j) {
      const int p = sk.parents[j];
      r.globals[b + j] = r.globals[b + p] * m.rotations[b + j];
      r.positions[b + j] = r.positions[b + p] + r.globals[b + p] * sk.offsets[j];
    }
  }
  return r;
}

}  // namespace sb::io
