// The C API (include/skelblend/skelblend.h) over the C++ one: every entry point catches everything,
// stores the message in a thread-local string and returns the status; handles own what their returned
// strings point to.
#include "skelblend/skelblend.h"

#include <atomic>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "api/session.h"
#include "model/infer/idmap.h"
#include "skelblend/skelblend.hpp"

struct sb_model {
  skelblend::Model model;
  std::vector<std::string> names;              // motion names (sb_model_motion_name points into them)
  std::vector<skelblend::Skeleton> skeletons;  // per motion, built at open so reads need no lock
};

struct sb_result {
  skelblend::Result result;
};

struct sb_training {
  std::string output;
  std::vector<std::string> clips, settings;
  skelblend::TrainOptions options;
  sb_train_progress_fn progress = nullptr;
  void* progress_user = nullptr;
  sb_train_message_fn message = nullptr;
  void* message_user = nullptr;
  std::atomic<bool> cancelled{false};
  bool ran = false;
  int group = 0;
  int64_t iteration = 0;
};

namespace {

thread_local std::string g_last_error;

sb_status fail(sb_status s, std::string message) {
  g_last_error = std::move(message);
  return s;
}

// Runs f; an exception becomes its status and message.
template <class F>
sb_status call(F&& f) {
  try {
    f();
    return SB_OK;
  } catch (const skelblend::Error& e) {
    return fail(static_cast<sb_status>(e.status()), e.what());
  } catch (const std::bad_alloc&) {
    return fail(SB_ERR_INTERNAL, "[skelblend] out of memory");
  } catch (const std::exception& e) {
    return fail(SB_ERR_INTERNAL, std::string("[skelblend] ") + e.what());
  } catch (...) {
    return fail(SB_ERR_INTERNAL, "[skelblend] unknown error");
  }
}

void need(const void* p, const char* fn, const char* what) {
  if (!p) throw skelblend::Error(skelblend::Status::invalid_argument, std::string("[") + fn + "] " + what + " is NULL");
}

void need_motion(const sb_model* m, int k, const char* fn) {
  if (k < 0 || k >= static_cast<int>(m->names.size()))
    throw skelblend::Error(skelblend::Status::unknown_motion, std::string("[") + fn + "] motion " + std::to_string(k) +
                                                                  " is not in the model (it has " +
                                                                  std::to_string(m->names.size()) + ")");
}

std::vector<std::string> settings_of(const char* const* settings, size_t n, const char* fn) {
  std::vector<std::string> v;
  if (n > 0) need(settings, fn, "settings");
  for (size_t i = 0; i < n; ++i) {
    need(settings[i], fn, "a setting");
    v.emplace_back(settings[i]);
  }
  return v;
}

skelblend::OpenOptions options_of(sb_device device, const char* const* settings, size_t n, const char* name,
                                  const char* fn) {
  skelblend::OpenOptions o;
  if (device != SB_DEVICE_CPU && device != SB_DEVICE_CUDA)
    throw skelblend::Error(skelblend::Status::invalid_argument,
                           std::string("[") + fn + "] unknown device " + std::to_string(static_cast<int>(device)));
  o.device = device == SB_DEVICE_CUDA ? skelblend::Device::cuda : skelblend::Device::cpu;
  o.settings = settings_of(settings, n, fn);
  if (name) o.name = name;
  return o;
}

sb_model* wrap(skelblend::Model m) {
  auto* h = new sb_model{std::move(m), {}, {}};
  h->names = h->model.motions();
  for (int k = 0; k < static_cast<int>(h->names.size()); ++k) h->skeletons.push_back(h->model.skeleton(k));
  return h;
}

skelblend::Pose pose_of(sb_pose p) {
  if (p != SB_POSE_FIXED && p != SB_POSE_RAW)
    throw skelblend::Error(skelblend::Status::invalid_argument,
                           "[sb_result] unknown pose " + std::to_string(static_cast<int>(p)));
  return p == SB_POSE_RAW ? skelblend::Pose::raw : skelblend::Pose::fixed;
}

void copy_out(const std::vector<double>& v, double* out, size_t capacity, const char* fn) {
  need(out, fn, "out");
  if (capacity < v.size())
    throw skelblend::Error(skelblend::Status::invalid_argument, std::string("[") + fn + "] needs room for " +
                                                                    std::to_string(v.size()) + " doubles, got " +
                                                                    std::to_string(capacity));
  std::memcpy(out, v.data(), v.size() * sizeof(double));
}

template <class F>
sb_status request(sb_result** out, const char* fn, F&& f) {
  return call([&] {
    need(out, fn, "out");
    *out = nullptr;
    *out = new sb_result{f()};
  });
}

// The C++ API's errors for arguments checked as they come (what sb::api throws for them is invalid_argument).
template <class F>
void as_argument(F&& f) {
  try {
    f();
  } catch (const sb::Error& e) {
    throw skelblend::Error(skelblend::Status::invalid_argument, e.message());
  }
}

}  // namespace

extern "C" {

const char* sb_version(void) { return SKELBLEND_VERSION; }
int sb_abi_version(void) { return SKELBLEND_ABI_VERSION; }
const char* sb_last_error(void) { return g_last_error.c_str(); }

sb_status sb_model_open(const char* path, sb_device device, const char* const* settings, size_t n_settings,
                        sb_model** out) {
  return call([&] {
    need(out, "sb_model_open", "out");
    *out = nullptr;
    need(path, "sb_model_open", "path");
    *out = wrap(skelblend::Model::open(path, options_of(device, settings, n_settings, nullptr, "sb_model_open")));
  });
}

sb_status sb_model_open_buffer(const void* data, size_t size, const char* name, sb_device device,
                               const char* const* settings, size_t n_settings, sb_model** out) {
  return call([&] {
    need(out, "sb_model_open_buffer", "out");
    *out = nullptr;
    need(data, "sb_model_open_buffer", "data");
    *out = wrap(skelblend::Model::open_buffer(data, size,
                                              options_of(device, settings, n_settings, name, "sb_model_open_buffer")));
  });
}

void sb_model_close(sb_model* model) { delete model; }

sb_status sb_model_device(const sb_model* model, sb_device* out) {
  return call([&] {
    need(model, "sb_model_device", "model");
    need(out, "sb_model_device", "out");
    *out = model->model.device() == skelblend::Device::cuda ? SB_DEVICE_CUDA : SB_DEVICE_CPU;
  });
}

sb_status sb_model_motion_count(const sb_model* model, int* out) {
  return call([&] {
    need(model, "sb_model_motion_count", "model");
    need(out, "sb_model_motion_count", "out");
    *out = static_cast<int>(model->names.size());
  });
}

sb_status sb_model_motion_name(const sb_model* model, int motion, const char** out) {
  return call([&] {
    need(model, "sb_model_motion_name", "model");
    need(out, "sb_model_motion_name", "out");
    need_motion(model, motion, "sb_model_motion_name");
    *out = model->names[motion].c_str();
  });
}

sb_status sb_model_find_motion(const sb_model* model, const char* name_or_index, int* out) {
  return call([&] {
    need(model, "sb_model_find_motion", "model");
    need(name_or_index, "sb_model_find_motion", "name_or_index");
    need(out, "sb_model_find_motion", "out");
    *out = model->model.find_motion(name_or_index);
  });
}

sb_status sb_model_motion_frames(const sb_model* model, int motion, int* out) {
  return call([&] {
    need(model, "sb_model_motion_frames", "model");
    need(out, "sb_model_motion_frames", "out");
    *out = model->model.frames(motion);
  });
}

sb_status sb_model_frame_time(const sb_model* model, int motion, double* out) {
  return call([&] {
    need(model, "sb_model_frame_time", "model");
    need(out, "sb_model_frame_time", "out");
    *out = model->model.frame_time(motion);
  });
}

sb_status sb_model_joint_count(const sb_model* model, int motion, int* out) {
  return call([&] {
    need(model, "sb_model_joint_count", "model");
    need(out, "sb_model_joint_count", "out");
    need_motion(model, motion, "sb_model_joint_count");
    *out = static_cast<int>(model->skeletons[motion].joints.size());
  });
}

sb_status sb_model_joint(const sb_model* model, int motion, int joint, const char** name, int* parent, double offset[3],
                         const char** channel_order) {
  return call([&] {
    need(model, "sb_model_joint", "model");
    need_motion(model, motion, "sb_model_joint");
    const auto& joints = model->skeletons[motion].joints;
    if (joint < 0 || joint >= static_cast<int>(joints.size()))
      throw skelblend::Error(skelblend::Status::invalid_argument, "[sb_model_joint] joint " + std::to_string(joint) +
                                                                      " is not in the skeleton (it has " +
                                                                      std::to_string(joints.size()) + ")");
    const skelblend::Joint& j = joints[joint];
    // Each output is optional: pass NULL for what is not needed.
    if (name) *name = j.name.c_str();
    if (parent) *parent = j.parent;
    if (offset)
      for (int i = 0; i < 3; ++i) offset[i] = j.offset[i];
    if (channel_order) *channel_order = j.channel_order.c_str();
  });
}

sb_status sb_model_contact_count(const sb_model* model, int motion, int* out) {
  return call([&] {
    need(model, "sb_model_contact_count", "model");
    need(out, "sb_model_contact_count", "out");
    need_motion(model, motion, "sb_model_contact_count");
    *out = static_cast<int>(model->skeletons[motion].contacts.size());
  });
}

sb_status sb_model_contact_joint(const sb_model* model, int motion, int contact, int* joint) {
  return call([&] {
    need(model, "sb_model_contact_joint", "model");
    need(joint, "sb_model_contact_joint", "joint");
    need_motion(model, motion, "sb_model_contact_joint");
    const auto& c = model->skeletons[motion].contacts;
    if (contact < 0 || contact >= static_cast<int>(c.size()))
      throw skelblend::Error(skelblend::Status::invalid_argument,
                             "[sb_model_contact_joint] contact " + std::to_string(contact) + " is not in the skeleton");
    *joint = c[contact];
  });
}

sb_status sb_blend(const sb_model* model, const char* map, uint64_t seed, sb_result** out) {
  return request(out, "sb_blend", [&] {
    need(model, "sb_blend", "model");
    need(map, "sb_blend", "map");
    return model->model.blend(map, seed);
  });
}

sb_status sb_blend_weights(const sb_model* model, const double* weights, int64_t frames, uint64_t seed,
                           sb_result** out) {
  return request(out, "sb_blend_weights", [&] {
    need(model, "sb_blend_weights", "model");
    need(weights, "sb_blend_weights", "weights");
    // The map limit (docs/id-map.md), checked before the caller's frames x motions doubles are read.
    const int64_t limit = sb::model::MapContext{}.max_frames;
    if (frames < 1 || frames > limit)
      throw skelblend::Error(skelblend::Status::invalid_argument,
                             "[sb_blend_weights] frames must be 1.." + std::to_string(limit) +
                                 " (the map length limit), got " + std::to_string(frames));
    const size_t n = static_cast<size_t>(frames) * model->names.size();
    return model->model.blend_weights(std::vector<double>(weights, weights + n), frames, seed);
  });
}

sb_status sb_generate(const sb_model* model, int motion, int64_t frames, uint64_t seed, sb_result** out) {
  return request(out, "sb_generate", [&] {
    need(model, "sb_generate", "model");
    return model->model.generate(motion, frames, seed);
  });
}

sb_status sb_reconstruct(const sb_model* model, int motion, sb_result** out) {
  return request(out, "sb_reconstruct", [&] {
    need(model, "sb_reconstruct", "model");
    return model->model.reconstruct(motion);
  });
}

void sb_result_free(sb_result* result) { delete result; }

#define SB_RESULT_SCALAR(fn, type, expr)        \
  sb_status fn(const sb_result* r, type* out) { \
    return call([&] {                           \
      need(r, #fn, "result");                   \
      need(out, #fn, "out");                    \
      *out = (expr);                            \
    });                                         \
  }
SB_RESULT_SCALAR(sb_result_frames, int, r->result.frames())
SB_RESULT_SCALAR(sb_result_joint_count, int, r->result.joints())
SB_RESULT_SCALAR(sb_result_contact_count, int, static_cast<int>(r->result.skeleton().contacts.size()))
SB_RESULT_SCALAR(sb_result_frame_time, double, r->result.frame_time())
SB_RESULT_SCALAR(sb_result_skeleton_motion, int, r->result.skeleton_motion())
SB_RESULT_SCALAR(sb_result_foot_fixed, int, r->result.foot_fixed() ? 1 : 0)
#undef SB_RESULT_SCALAR

sb_status sb_result_quaternions(const sb_result* r, sb_pose pose, double* out, size_t capacity) {
  return call([&] {
    need(r, "sb_result_quaternions", "result");
    copy_out(r->result.quaternions(pose_of(pose)), out, capacity, "sb_result_quaternions");
  });
}

sb_status sb_result_euler(const sb_result* r, sb_pose pose, double* out, size_t capacity) {
  return call([&] {
    need(r, "sb_result_euler", "result");
    copy_out(r->result.euler(pose_of(pose)), out, capacity, "sb_result_euler");
  });
}

sb_status sb_result_root_positions(const sb_result* r, sb_pose pose, double* out, size_t capacity) {
  return call([&] {
    need(r, "sb_result_root_positions", "result");
    copy_out(r->result.root_positions(pose_of(pose)), out, capacity, "sb_result_root_positions");
  });
}

sb_status sb_result_contacts(const sb_result* r, double* out, size_t capacity) {
  return call([&] {
    need(r, "sb_result_contacts", "result");
    copy_out(r->result.contacts(), out, capacity, "sb_result_contacts");
  });
}

sb_status sb_result_text(const sb_result* r, sb_text which, char* buf, size_t capacity, size_t* size) {
  return call([&] {
    need(r, "sb_result_text", "result");
    need(size, "sb_result_text", "size");
    std::string t;
    switch (which) {
      case SB_TEXT_BVH:
        t = r->result.bvh(skelblend::Pose::fixed);
        break;
      case SB_TEXT_RAW_BVH:
        t = r->result.bvh(skelblend::Pose::raw);
        break;
      case SB_TEXT_CONTACTS_CSV:
        t = r->result.contacts_csv();
        break;
      default:
        throw skelblend::Error(skelblend::Status::invalid_argument,
                               "[sb_result_text] unknown text " + std::to_string(static_cast<int>(which)));
    }
    *size = t.size();
    if (!buf) return;
    if (capacity <= t.size())
      throw skelblend::Error(skelblend::Status::invalid_argument, "[sb_result_text] needs room for " +
                                                                      std::to_string(t.size() + 1) + " bytes, got " +
                                                                      std::to_string(capacity));
    std::memcpy(buf, t.c_str(), t.size() + 1);
  });
}

sb_status sb_result_write_bvh(const sb_result* r, sb_pose pose, const char* path) {
  return call([&] {
    need(r, "sb_result_write_bvh", "result");
    need(path, "sb_result_write_bvh", "path");
    r->result.write_bvh(path, pose_of(pose));
  });
}

sb_status sb_result_write_contacts(const sb_result* r, const char* path) {
  return call([&] {
    need(r, "sb_result_write_contacts", "result");
    need(path, "sb_result_write_contacts", "path");
    r->result.write_text(path, r->result.contacts_csv());
  });
}

sb_status sb_result_write_sidecar(const sb_result* r, const char* path, const char* bvh_file, const char* contacts_file,
                                  const char* raw_file) {
  return call([&] {
    need(r, "sb_result_write_sidecar", "result");
    need(path, "sb_result_write_sidecar", "path");
    need(bvh_file, "sb_result_write_sidecar", "bvh_file");
    need(contacts_file, "sb_result_write_sidecar", "contacts_file");
    r->result.write_text(path, r->result.sidecar(bvh_file, contacts_file, raw_file ? raw_file : ""));
  });
}

sb_status sb_training_create(const char* output, sb_training** out) {
  return call([&] {
    need(out, "sb_training_create", "out");
    *out = nullptr;
    need(output, "sb_training_create", "output");
    if (!*output)
      throw skelblend::Error(skelblend::Status::invalid_argument, "[sb_training_create] output is an empty path");
    auto* t = new sb_training;
    t->output = output;
    *out = t;
  });
}

void sb_training_free(sb_training* training) { delete training; }

sb_status sb_training_add_clip(sb_training* training, const char* clip) {
  return call([&] {
    need(training, "sb_training_add_clip", "training");
    need(clip, "sb_training_add_clip", "clip");
    as_argument([&] { (void)sb::api::training_clip(clip); });
    training->clips.emplace_back(clip);
  });
}

sb_status sb_training_set(sb_training* training, const char* setting) {
  return call([&] {
    need(training, "sb_training_set", "training");
    need(setting, "sb_training_set", "setting");
    as_argument([&] { (void)sb::api::training_options("train", "paper", {setting}); });
    training->settings.emplace_back(setting);
  });
}

sb_status sb_training_set_preset(sb_training* training, const char* preset) {
  return call([&] {
    need(training, "sb_training_set_preset", "training");
    need(preset, "sb_training_set_preset", "preset");
    as_argument([&] { (void)sb::api::training_options("train", preset, {}); });
    training->options.preset = preset;
  });
}

sb_status sb_training_set_device(sb_training* training, sb_device device) {
  return call([&] {
    need(training, "sb_training_set_device", "training");
    training->options.device = options_of(device, nullptr, 0, nullptr, "sb_training_set_device").device;
  });
}

sb_status sb_training_set_flags(sb_training* training, unsigned flags) {
  return call([&] {
    need(training, "sb_training_set_flags", "training");
    if (flags & ~(SB_TRAIN_FORCE | SB_TRAIN_RESUME))
      throw skelblend::Error(skelblend::Status::invalid_argument,
                             "[sb_training_set_flags] unknown flags " + std::to_string(flags));
    training->options.force = (flags & SB_TRAIN_FORCE) != 0;
    training->options.resume = (flags & SB_TRAIN_RESUME) != 0;
  });
}

sb_status sb_training_set_checkpoint_minutes(sb_training* training, double minutes) {
  return call([&] {
    need(training, "sb_training_set_checkpoint_minutes", "training");
    if (!(minutes >= 0 && minutes <= 1e9))
      throw skelblend::Error(
          skelblend::Status::invalid_argument,
          "[sb_training_set_checkpoint_minutes] minutes must be 0..1e9, got " + std::to_string(minutes));
    training->options.checkpoint_minutes = minutes;
  });
}

sb_status sb_training_set_lenient(sb_training* training, int lenient) {
  return call([&] {
    need(training, "sb_training_set_lenient", "training");
    training->options.lenient = lenient != 0;
  });
}

sb_status sb_training_set_scene(sb_training* training, const char* skeleton, const char* take) {
  return call([&] {
    need(training, "sb_training_set_scene", "training");
    training->options.skeleton = skeleton ? skeleton : "";
    training->options.take = take ? take : "";
  });
}

sb_status sb_training_set_progress(sb_training* training, sb_train_progress_fn fn, void* user) {
  return call([&] {
    need(training, "sb_training_set_progress", "training");
    training->progress = fn;
    training->progress_user = user;
  });
}

sb_status sb_training_set_message(sb_training* training, sb_train_message_fn fn, void* user) {
  return call([&] {
    need(training, "sb_training_set_message", "training");
    training->message = fn;
    training->message_user = user;
  });
}

sb_status sb_training_run(sb_training* training) {
  skelblend::TrainOutcome outcome = skelblend::TrainOutcome::trained;
  const sb_status st = call([&] {
    need(training, "sb_training_run", "training");
    if (training->ran)
      throw skelblend::Error(skelblend::Status::invalid_argument,
                             "[sb_training_run] " + training->output + ": this training has already run");
    training->ran = true;
    sb_training& t = *training;
    skelblend::TrainOptions o = t.options;
    o.settings = t.settings;
    skelblend::Training* self = nullptr;
    // Every iteration: the caller's callback (non-zero cancels), then the flag sb_training_cancel sets.
    o.progress = [&](const skelblend::TrainProgress& p) {
      if (t.progress) {
        sb_train_progress c{};
        c.group = p.group;
        c.groups = p.groups;
        c.first_stage = p.stages.empty() ? 0 : p.stages.front();
        c.last_stage = p.stages.empty() ? 0 : p.stages.back();
        c.iteration = p.iteration;
        c.iterations = p.iterations;
        c.done = p.done;
        c.fraction = p.fraction;
        c.eta_seconds = p.eta_seconds;
        c.iterations_per_second = p.iterations_per_second;
        c.critic = p.critic;
        c.gp = p.gp;
        c.adversarial = p.adversarial;
        c.contact = p.contact;
        c.reconstruction = p.reconstruction;
        if (t.progress(&c, t.progress_user) != 0) t.cancelled.store(true);
      }
      if (t.cancelled.load()) self->cancel();
    };
    if (t.message)
      o.message = [&](const std::string& text, bool warning) {
        t.message(text.c_str(), warning ? 1 : 0, t.message_user);
      };
    skelblend::Training run(t.clips, t.output, std::move(o));
    self = &run;
    if (t.cancelled.load()) run.cancel();
    try {
      outcome = run.run();
    } catch (...) {
      t.group = run.group();
      t.iteration = run.iteration();
      throw;
    }
    t.group = run.group();
    t.iteration = run.iteration();
  });
  if (st != SB_OK || outcome != skelblend::TrainOutcome::cancelled) return st;
  return fail(SB_CANCELLED, "[train] cancelled: saved " + training->output + " at group " +
                                std::to_string(training->group) + " iteration " + std::to_string(training->iteration) +
                                "; continue with SB_TRAIN_RESUME");
}

sb_status sb_training_cancel(sb_training* training) {
  return call([&] {
    need(training, "sb_training_cancel", "training");
    training->cancelled.store(true);
  });
}

sb_status sb_training_position(const sb_training* training, int* group, int64_t* iteration) {
  return call([&] {
    need(training, "sb_training_position", "training");
    if (group) *group = training->group;
    if (iteration) *iteration = training->iteration;
  });
}

}  // extern "C"
