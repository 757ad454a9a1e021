// Foot-contact labels (SPEC §2): on FK world positions at the effective rate, label_{j,0} = 0 and
// label_{j,t} = [|p_{j,t} - p_{j,t-1}| < threshold], binary and unsmoothed. Checked by
// tests/io/test_fk_contacts.cpp (a real walk alternates between the feet).
#pragma once
#include <Eigen/Dense>

#include "io/clip.h"
#include "io/fk.h"
#include "io/motion.h"

namespace sb::io {

// n_c x T matrix of 0/1 labels, rows in the skeleton's contact order.
Eigen::MatrixXd contact_labels(const Skeleton& sk, const Motion& m);
Eigen::MatrixXd contact_labels(const Skeleton& sk, const FkResult& fk);
// The same labels of a streamed clip's motion, made `block` frames at a time (each block with the frame
// before it, whose FK the first label needs).
Eigen::MatrixXd contact_labels(const StreamedClip& c, int block = 2048);

}  // namespace sb::io
