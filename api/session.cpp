// Opening a model and answering inference requests (api/session.h).
#include "api/session.h"

#include "kernels/cuda_backend.h"
#include "model/config/options.h"
#include "model/config/settings.h"

namespace sb::api {

namespace {

// "[options] unknown option 'x'" -> "unknown option 'x'": the verb's own tag goes in front instead.
std::string untagged(const std::string& msg) {
  if (!msg.empty() && msg[0] == '[') {
    const auto close = msg.find("] ");
    if (close != std::string::npos) return msg.substr(close + 2);
  }
  return msg;
}

// The options a setting may change: the §9 ones (what training does not depend on), and their section's title.
std::string inference_option_names() {
  std::string s;
  for (const auto& spec : model::option_specs())
    if (spec.section_id == model::OptionSection::inference) (s += s.empty() ? "" : ", ") += spec.name;
  return s;
}
std::string inference_section() {
  for (const auto& spec : model::option_specs())
    if (spec.section_id == model::OptionSection::inference) return spec.section;
  return "";
}

std::shared_ptr<const OpenedModel> finish_open(const std::string& verb, model::Model m, const std::string& path,
                                               const std::vector<std::string>& sets, Device device) {
  auto om = std::make_shared<OpenedModel>();
  om->path = path;
  om->device = device;
  const model::Options stored = m.options;
  for (const auto& s : sets) m.options.assign(s);
  if (const std::optional<int> from = model::Settings(m.options).skeleton_from) {
    const int64_t k = *from;
    if (k >= m.K())
      throw ArgumentError(
          fmt::format("[{}] skeleton_from={}: {} has {} motions (0..{})", verb, k, path, m.K(), m.K() - 1));
  }
  const auto a = stored.items(), b = m.options.items();
  for (size_t i = 0; i < a.size(); ++i)
    if (a[i].second != b[i].second) om->overrides.push_back(b[i]);
  if (device != Device::CPU) model::to_device(m, device);
  om->model = std::move(m);
  return om;
}

// The model is only read by inference (see the header); sample() takes it mutable because the stage
// forward is shared with training, which does update it.
model::Model& readable(const OpenedModel& om) { return const_cast<model::Model&>(om.model); }

std::unique_ptr<Inference> run(const OpenedModel& om, std::unique_ptr<Inference> inf, std::optional<uint64_t> seed,
                               std::optional<int> reconstruct_motion) {
  inf->record.map = &inf->map;
  inf->record.model_path = om.path;
  inf->record.seed = seed;
  inf->record.inference_overrides = om.overrides;
  inf->sample = reconstruct_motion ? model::reconstruct(readable(om), *reconstruct_motion)
                                   : model::sample(readable(om), inf->map, *seed);
  inf->built =
      build_output(om.model, inf->sample, reconstruct_motion ? std::vector<double>{} : inf->map.switch_points());
  return inf;
}

void check_motion(const std::string& verb, const OpenedModel& om, int k) {
  const model::Model& m = om.model;
  SB_CHECK(k >= 0 && k < m.K(), "[{}] motion {} is not in {} (it has {}: {})", verb, k, om.path, m.K(),
           fmt::join(m.names(), ", "));
}

}  // namespace

void check_settings(const std::string& verb, const std::vector<std::string>& sets) {
  model::Options probe;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw SettingError(fmt::format("[{}] --set expects NAME=VALUE, got '{}'", verb, s));
    const std::string name = s.substr(0, eq);
    try {
      const model::OptionSpec& spec = model::option_spec(name);
      if (spec.section_id != model::OptionSection::inference)
        throw SettingError(
            fmt::format("[{}] --set {}: '{}' is a training option ({}), fixed in the model; {} accepts "
                        "only the {} options: {}",
                        verb, s, name, spec.section, verb, inference_section(), inference_option_names()));
      probe.assign(s);
    } catch (const SettingError&) {
      throw;
    } catch (const sb::Error& e) {
      throw SettingError(fmt::format("[{}] --set {}: {}", verb, s, untagged(e.message())));
    }
  }
}

void check_device(const std::string& verb, Device device) {
  if (device != Device::CUDA) return;
  if (!cuda::compiled())
    throw DeviceError(
        fmt::format("[{}] device cuda: this skelblend was built without CUDA (no nvcc at build time); "
                    "use cpu",
                    verb));
  if (!cuda::available())
    throw DeviceError(fmt::format("[{}] device cuda: this machine has no usable CUDA device; use cpu", verb));
}

std::shared_ptr<const OpenedModel> open_model(const std::string& verb, const std::string& path,
                                              const std::vector<std::string>& sets, Device device) {
  // The settings and the device are checked before the (slower) model load, so a typo fails at once.
  check_settings(verb, sets);
  check_device(verb, device);
  return finish_open(verb, model::load_model(path), path, sets, device);
}

std::shared_ptr<const OpenedModel> open_model_bytes(const std::string& verb, const uint8_t* data, size_t size,
                                                    const std::string& name, const std::vector<std::string>& sets,
                                                    Device device) {
  check_settings(verb, sets);
  check_device(verb, device);
  SB_CHECK(data != nullptr || size == 0, "[{}] {}: no buffer given", verb, name);
  return finish_open(verb, model::load_model_bytes(data, size, name), name, sets, device);
}

int resolve_motion(const std::string& verb, const model::Model& m, const std::string& model_path,
                   const std::string& arg) {
  const auto names = m.names();
  const bool digits = !arg.empty() && arg.find_first_not_of("0123456789") == std::string::npos;
  if (digits) {
    // Long digit strings are simply out of range: compare as text length first (no overflow).
    if (arg.size() <= 9) {
      const int k = std::stoi(arg);
      if (k < m.K()) return k;
    }
    throw sb::Error(fmt::format("[{}] motion {} is not in {} (it has {}: {})", verb, arg, model_path, m.K(),
                                fmt::join(names, ", ")));
  }
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k] == arg) return static_cast<int>(k);
  throw sb::Error(fmt::format("[{}] motion '{}' is not in {} (it has {}: {})", verb, arg, model_path, m.K(),
                              fmt::join(names, ", ")));
}

std::unique_ptr<Inference> blend(const OpenedModel& om, const std::string& map_arg, uint64_t seed) {
  auto inf = std::make_unique<Inference>();
  inf->record.verb = "blend";
  inf->map = model::read_map_argument(map_arg, model::map_context(om.model));
  return run(om, std::move(inf), seed, std::nullopt);
}

std::unique_ptr<Inference> blend_weights(const OpenedModel& om, const std::vector<double>& weights, int64_t frames,
                                         uint64_t seed) {
  const model::MapContext limits;
  SB_CHECK(frames >= 1 && frames <= limits.max_frames, "[blend] weights over {} frames: the length must be 1..{}",
           frames, limits.max_frames);
  const int64_t K = om.model.K();
  SB_CHECK(weights.size() == static_cast<size_t>(frames * K),
           "[blend] {} weights given for {} frames x {} motions (expected {})", weights.size(), frames, K, frames * K);
  auto inf = std::make_unique<Inference>();
  inf->record.verb = "blend";
  inf->map = model::map_from_weights(weights, frames, K);
  return run(om, std::move(inf), seed, std::nullopt);
}

std::unique_ptr<Inference> generate(const OpenedModel& om, int motion, int64_t frames, uint64_t seed, int index,
                                    int count) {
  check_motion("generate", om, motion);
  const model::MapContext limits;
  SB_CHECK(frames >= 0 && frames <= limits.max_frames, "[generate] {} frames: the length must be 1..{} frames", frames,
           limits.max_frames);
  auto inf = std::make_unique<Inference>();
  inf->record.verb = "generate";
  inf->record.motion = motion;
  inf->record.index = index;
  inf->record.count = count;
  inf->map = model::constant_map(motion, frames > 0 ? frames : om.model.motions[motion].frames(), om.model.K());
  return run(om, std::move(inf), seed, std::nullopt);
}

std::unique_ptr<Inference> reconstruct(const OpenedModel& om, int motion) {
  check_motion("reconstruct", om, motion);
  auto inf = std::make_unique<Inference>();
  inf->record.verb = "reconstruct";
  inf->record.motion = motion;
  inf->map = model::constant_map(motion, om.model.motions[motion].frames(), om.model.K());
  return run(om, std::move(inf), std::nullopt, motion);
}

std::string sidecar_of(const OpenedModel& om, const Inference& inf, const SidecarFiles& files) {
  return sidecar_json(om.model, inf.sample, inf.built, inf.record, files);
}

model::ClipSource training_clip(const std::string& arg) {
  try {
    return model::parse_clip_source(arg);
  } catch (const sb::Error& e) {
    throw ArgumentError(e.message());
  }
}

model::Options training_options(const std::string& verb, const std::string& preset,
                                const std::vector<std::string>& sets) {
  model::Options o;
  try {
    o = model::Options::preset(preset);
  } catch (const sb::Error& e) {
    throw SettingError(fmt::format("[{}] preset {}: {}", verb, preset, untagged(e.message())));
  }
  for (const auto& s : sets) {
    try {
      o.assign(s);
    } catch (const sb::Error& e) {
      throw SettingError(fmt::format("[{}] setting {}: {}", verb, s, untagged(e.message())));
    }
  }
  return o;
}

std::unique_ptr<model::TrainingRun> prepare_training(const std::string& verb, const TrainRequest& request,
                                                     model::TrainingRun::NoteFn note) {
  // Arguments first, in the CLI's order (before anything is read): clips, output, options, device.
  if (request.clips.empty()) throw ArgumentError(fmt::format("[{}] expected at least one clip", verb));
  if (request.output.empty()) throw ArgumentError(fmt::format("[{}] no model file given to write", verb));
  if (!(request.checkpoint_minutes >= 0 && request.checkpoint_minutes <= 1e9))
    throw ArgumentError(
        fmt::format("[{}] checkpoint minutes must be 0..1e9, got {}", verb, request.checkpoint_minutes));
  model::TrainingRunSpec spec;
  for (const auto& c : request.clips) {
    spec.clips.push_back(training_clip(c));
    spec.clips.back().scene = {request.skeleton, request.take};
  }
  if (request.resume) {
    if (!request.sets.empty() || request.preset != "paper")
      throw ArgumentError(fmt::format(
          "[{}] resume continues with the options stored in the model; give no settings and no preset", verb));
  } else {
    spec.options = training_options(verb, request.preset, request.sets);
  }
  check_device(verb, request.device);
  spec.output = request.output;
  spec.resume = request.resume;
  spec.force = request.force;
  spec.lenient = request.lenient;
  spec.device = request.device;
  spec.checkpoint_minutes = request.checkpoint_minutes;
  return std::make_unique<model::TrainingRun>(std::move(spec), std::move(note));
}

}  // namespace sb::api
