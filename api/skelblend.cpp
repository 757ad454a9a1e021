// The C++ embedding API (include/skelblend/skelblend.hpp) over api/session.h: sb::Error becomes
// skelblend::Error with the Status of what failed (the message unchanged), results are read out of the
// decoded motions.
#include "skelblend/skelblend.hpp"

#include <atomic>
#include <new>

#include "api/session.h"
#include "io/atomic_file.h"
#include "io/bvh.h"

namespace skelblend {

namespace detail {

struct ModelImpl {
  std::shared_ptr<const sb::api::OpenedModel> om;
};

struct TrainingImpl {
  std::vector<std::string> clips;
  std::string output;
  TrainOptions options;
  std::atomic<bool> cancelled{false};
  bool ran = false;
  int group = 0;
  int64_t iteration = 0;
};

struct ResultImpl {
  std::shared_ptr<const sb::api::OpenedModel> om;  // keeps the model alive as long as the result
  std::unique_ptr<sb::api::Inference> inf;
  Skeleton skeleton;
};

}  // namespace detail

namespace {

using sb::api::OpenedModel;

// Runs f, turning every exception into skelblend::Error: bad settings are bad arguments, sb::Error
// takes `status` (what the call was doing), anything else is internal.
template <class F>
auto guarded(Status status, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const sb::api::ArgumentError& e) {
    throw Error(Status::invalid_argument, e.message());
  } catch (const sb::api::DeviceError& e) {
    throw Error(Status::device, e.message());
  } catch (const sb::Error& e) {
    throw Error(status, e.message());
  } catch (const std::bad_alloc&) {
    throw Error(Status::internal, "[skelblend] out of memory");
  } catch (const std::exception& e) {
    throw Error(Status::internal, std::string("[skelblend] ") + e.what());
  }
}

sb::Device engine_device(Device d) { return d == Device::cuda ? sb::Device::CUDA : sb::Device::CPU; }

// An unavailable device fails before the file is read (the same message the open would give).
void check_device(Device d) {
  try {
    sb::api::check_device("open", engine_device(d));
  } catch (const sb::api::DeviceError& e) {
    throw Error(Status::device, e.message());
  }
}

const OpenedModel& opened(const std::shared_ptr<const detail::ModelImpl>& impl) {
  if (!impl) throw Error(Status::invalid_argument, "[skelblend] the model is empty (moved from)");
  return *impl->om;
}

void check_motion(const OpenedModel& om, int k) {
  if (k < 0 || k >= om.model.K())
    throw Error(Status::unknown_motion, fmt::format("[skelblend] motion {} is not in {} (it has {}: {})", k, om.path,
                                                    om.model.K(), fmt::join(om.model.names(), ", ")));
}

Skeleton skeleton_of(const sb::io::Skeleton& sk) {
  Skeleton s;
  for (int j = 0; j < sk.num_joints(); ++j) {
    Joint jt;
    jt.name = sk.names[j];
    jt.parent = sk.parents[j];
    jt.offset = {sk.offsets[j].x(), sk.offsets[j].y(), sk.offsets[j].z()};
    jt.channel_order = sk.orders[j].name();
    s.joints.push_back(std::move(jt));
  }
  s.contacts = sk.contacts;
  return s;
}

const sb::io::Motion& motion_of(const detail::ResultImpl& r, Pose pose) {
  return pose == Pose::raw ? r.inf->built.decoded.decoded.motion : r.inf->built.final_motion;
}

std::shared_ptr<const detail::ResultImpl> finish(std::shared_ptr<const OpenedModel> om,
                                                 std::unique_ptr<sb::api::Inference> inf) {
  auto r = std::make_shared<detail::ResultImpl>();
  r->skeleton = skeleton_of(inf->built.motion_of(om->model).skeleton);
  r->om = std::move(om);
  r->inf = std::move(inf);
  return r;
}

}  // namespace

std::string version() { return SKELBLEND_VERSION; }

// ---- Model ------------------------------------------------------------------------------------------

Model Model::open(const std::string& path, const OpenOptions& options) {
  check_device(options.device);
  // Read first, so an unreadable file is an I/O error and everything after it a model error.
  const std::vector<uint8_t> bytes = guarded(Status::io, [&] { return sb::io::read_file_bytes(path, "open"); });
  return Model(guarded(Status::bad_model, [&] {
    auto impl = std::make_shared<detail::ModelImpl>();
    impl->om = sb::api::open_model_bytes("open", bytes.data(), bytes.size(), path, options.settings,
                                         engine_device(options.device));
    return std::shared_ptr<const detail::ModelImpl>(impl);
  }));
}

Model Model::open_buffer(const void* data, size_t size, const OpenOptions& options) {
  check_device(options.device);
  if (!data) throw Error(Status::invalid_argument, "[open] no buffer given (null pointer)");
  return Model(guarded(Status::bad_model, [&] {
    auto impl = std::make_shared<detail::ModelImpl>();
    impl->om = sb::api::open_model_bytes("open", static_cast<const uint8_t*>(data), size, options.name,
                                         options.settings, engine_device(options.device));
    return std::shared_ptr<const detail::ModelImpl>(impl);
  }));
}

const std::string& Model::id() const { return opened(impl_).model.id; }

Device Model::device() const { return opened(impl_).device == sb::Device::CUDA ? Device::cuda : Device::cpu; }

std::vector<std::string> Model::motions() const { return opened(impl_).model.names(); }

int Model::find_motion(const std::string& name_or_index) const {
  const OpenedModel& om = opened(impl_);
  return guarded(Status::unknown_motion,
                 [&] { return sb::api::resolve_motion("skelblend", om.model, om.path, name_or_index); });
}

int Model::frames(int motion) const {
  const OpenedModel& om = opened(impl_);
  check_motion(om, motion);
  return om.model.motions[motion].frames();
}

double Model::frame_time(int motion) const {
  const OpenedModel& om = opened(impl_);
  check_motion(om, motion);
  return om.model.motions[motion].frame_time;
}

Skeleton Model::skeleton(int motion) const {
  const OpenedModel& om = opened(impl_);
  check_motion(om, motion);
  return skeleton_of(om.model.motions[motion].skeleton);
}

Result Model::blend(const std::string& map, uint64_t seed) const {
  const OpenedModel& om = opened(impl_);
  // Map errors are the parser's ("[idmap] ..."); anything after the parse is internal.
  auto inf = guarded(Status::bad_map, [&] { return sb::api::blend(om, map, seed); });
  return Result(finish(impl_->om, std::move(inf)));
}

Result Model::blend_weights(const std::vector<double>& weights, int64_t frames, uint64_t seed) const {
  const OpenedModel& om = opened(impl_);
  auto inf = guarded(Status::invalid_argument, [&] { return sb::api::blend_weights(om, weights, frames, seed); });
  return Result(finish(impl_->om, std::move(inf)));
}

Result Model::generate(int motion, int64_t frames, uint64_t seed) const {
  const OpenedModel& om = opened(impl_);
  check_motion(om, motion);
  auto inf = guarded(Status::invalid_argument, [&] { return sb::api::generate(om, motion, frames, seed); });
  return Result(finish(impl_->om, std::move(inf)));
}

Result Model::reconstruct(int motion) const {
  const OpenedModel& om = opened(impl_);
  check_motion(om, motion);
  auto inf = guarded(Status::internal, [&] { return sb::api::reconstruct(om, motion); });
  return Result(finish(impl_->om, std::move(inf)));
}

// ---- Result -----------------------------------------------------------------------------------------

int Result::frames() const { return impl_->inf->built.final_motion.frames; }
int Result::joints() const { return static_cast<int>(impl_->skeleton.joints.size()); }
double Result::frame_time() const { return impl_->inf->built.final_motion.frame_time; }
int Result::skeleton_motion() const { return impl_->inf->built.decoded.skeleton_motion; }
const Skeleton& Result::skeleton() const { return impl_->skeleton; }
bool Result::foot_fixed() const { return impl_->inf->built.foot_fixed; }

std::vector<double> Result::quaternions(Pose pose) const {
  const sb::io::Motion& m = motion_of(*impl_, pose);
  std::vector<double> q;
  q.reserve(m.rotations.size() * 4);
  for (const auto& R : m.rotations) {
    Eigen::Quaterniond e(R);
    e.normalize();
    if (e.w() < 0) e.coeffs() = -e.coeffs();  // one of the two signs, always the same: w >= 0
    q.insert(q.end(), {e.w(), e.x(), e.y(), e.z()});
  }
  return q;
}

std::vector<double> Result::euler(Pose pose) const {
  const sb::io::Motion& m = motion_of(*impl_, pose);
  const sb::io::Skeleton& sk = impl_->inf->built.motion_of(impl_->om->model).skeleton;
  const int J = sk.num_joints();
  std::vector<double> out;
  out.reserve(m.rotations.size() * 3);
  for (int t = 0; t < m.frames; ++t)
    for (int j = 0; j < J; ++j) {
      const Eigen::Vector3d e = sb::io::matrix_to_euler(m.rot(t, j, J), sk.orders[j]);
      out.insert(out.end(), {e[0], e[1], e[2]});
    }
  return out;
}

std::vector<double> Result::root_positions(Pose pose) const {
  const sb::io::Motion& m = motion_of(*impl_, pose);
  std::vector<double> out;
  out.reserve(m.root_positions.size() * 3);
  for (const auto& p : m.root_positions) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

std::vector<double> Result::contacts() const {
  const Eigen::MatrixXd& c = impl_->inf->built.decoded.decoded.contacts;
  std::vector<double> out(static_cast<size_t>(c.size()));
  for (Eigen::Index i = 0; i < c.rows(); ++i)
    for (Eigen::Index t = 0; t < c.cols(); ++t) out[static_cast<size_t>(i * c.cols() + t)] = c(i, t);
  return out;
}

std::string Result::bvh(Pose pose) const {
  return guarded(Status::internal, [&] {
    return sb::io::format_bvh(sb::api::output_bvh(impl_->om->model, impl_->inf->built, pose == Pose::raw, "bvh"));
  });
}

std::string Result::contacts_csv() const { return sb::api::contacts_csv(impl_->om->model, impl_->inf->built); }

std::string Result::sidecar(const std::string& bvh_file, const std::string& contacts_file,
                            const std::string& raw_file) const {
  return guarded(Status::internal, [&] {
    return sb::api::sidecar_of(*impl_->om, *impl_->inf, {bvh_file, contacts_file, raw_file});
  });
}

void Result::write_bvh(const std::string& path, Pose pose) const { write_text(path, bvh(pose)); }

void Result::write_text(const std::string& path, const std::string& text) const {
  guarded(Status::io, [&] { sb::io::write_file_atomic(path, text, "skelblend"); });
}

// ---- Training ---------------------------------------------------------------------------------------

Training::Training(std::vector<std::string> clips, std::string output, TrainOptions options)
    : impl_(std::make_unique<detail::TrainingImpl>()) {
  impl_->clips = std::move(clips);
  impl_->output = std::move(output);
  impl_->options = std::move(options);
}

Training::~Training() = default;
Training::Training(Training&&) noexcept = default;
Training& Training::operator=(Training&&) noexcept = default;

void Training::cancel() {
  if (impl_) impl_->cancelled.store(true);
}

int Training::group() const { return impl_ ? impl_->group : 0; }
int64_t Training::iteration() const { return impl_ ? impl_->iteration : 0; }

TrainOutcome Training::run() {
  if (!impl_) throw Error(Status::invalid_argument, "[train] the training is empty (moved from)");
  detail::TrainingImpl& t = *impl_;
  if (t.ran) throw Error(Status::invalid_argument, "[train] " + t.output + ": this training has already run");
  t.ran = true;
  const TrainOptions& o = t.options;
  sb::api::TrainRequest req;
  req.clips = t.clips;
  req.output = t.output;
  req.preset = o.preset;
  req.sets = o.settings;
  req.device = engine_device(o.device);
  req.resume = o.resume;
  req.force = o.force;
  req.checkpoint_minutes = o.checkpoint_minutes;
  req.lenient = o.lenient;
  req.skeleton = o.skeleton;
  req.take = o.take;
  return guarded(Status::io, [&] {
    using sb::model::TrainingRun;
    TrainingRun::NoteFn note;
    if (o.message)
      note = [&](TrainingRun::Note kind, const std::string& text) {
        o.message(text, kind == TrainingRun::Note::warning);
      };
    std::unique_ptr<TrainingRun> run = sb::api::prepare_training("train", req, note);
    const auto position = [&] {
      t.group = run->trainer().state().group + 1;
      t.iteration = run->trainer().state().iteration;
    };
    position();
    const TrainingRun::Outcome out = run->run(
        [&](const sb::model::RunProgress& rp) {
          if (!o.progress) return;
          TrainProgress p;
          p.group = rp.step.group + 1;
          p.groups = rp.step.groups;
          p.stages = rp.step.stages;
          p.iteration = rp.step.iteration;
          p.iterations = rp.step.iterations;
          p.done = rp.done;
          p.fraction = rp.fraction;
          p.eta_seconds = rp.eta_s;
          p.iterations_per_second = rp.iterations_per_s;
          p.critic = rp.step.losses.critic;
          p.gp = rp.step.losses.gp;
          p.adversarial = rp.step.losses.adversarial;
          p.contact = rp.step.losses.contact;
          p.reconstruction = rp.step.losses.reconstruction;
          o.progress(p);
        },
        [&] { return t.cancelled.load(); });
    position();
    switch (out) {
      case TrainingRun::Outcome::interrupted:
        return TrainOutcome::cancelled;
      case TrainingRun::Outcome::already_trained:
        return TrainOutcome::already_trained;
      case TrainingRun::Outcome::trained:
        break;
    }
    return TrainOutcome::trained;
  });
}

TrainOutcome train(const std::vector<std::string>& clips, const std::string& output, const TrainOptions& options) {
  return Training(clips, output, options).run();
}

}  // namespace skelblend
