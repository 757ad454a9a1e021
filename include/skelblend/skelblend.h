/* skelblend's C API (a stable C ABI for game engines and other languages: opaque handles, plain types).
 * Open a trained model once, then ask it for blends, variations and reconstructions and read back local
 * rotations, root positions, contacts, BVH and sidecar text. The same bytes as the skelblend CLI for the
 * same model, map and seed. Train a model on clips too (sb_training_*), as `skelblend train` does: the
 * same model bytes for the same seed and settings, with a progress callback and cancellation.
 *
 * Errors: every function returns an sb_status; on failure sb_last_error() gives the message of the last
 * failed call on the calling thread (thread-local, valid until that thread's next failing call). No C++
 * exception ever leaves a function of this API. A model handle may be used by several threads at once
 * (results equal serial ones); a result handle is immutable. Versioning and ABI: docs/api.md.
 * Checked by tests/api/test_api.cpp, tests/api/test_api_errors.cpp, tests/api/test_api_train.cpp and
 * tools/examples/ (tests/api/test_api_install.cpp). */
#ifndef SKELBLEND_H
#define SKELBLEND_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SKELBLEND_ABI_VERSION 1

typedef enum sb_status {
  SB_OK = 0,
  SB_ERR_ARGUMENT = 1, /* a null pointer, a bad setting or index, a buffer of the wrong size */
  SB_ERR_IO = 2,       /* a file that cannot be read or written */
  SB_ERR_MODEL = 3,    /* not a model file, truncated (a buffer that is too short), damaged, newer */
  SB_ERR_MAP = 4,      /* a map that does not parse or names no trained motion */
  SB_ERR_MOTION = 5,   /* a motion index or name the model does not hold */
  SB_ERR_DEVICE = 6,   /* the device is not available */
  SB_ERR_INTERNAL = 7,
  SB_CANCELLED = 8 /* sb_training_run only: cancelled; the model is saved and resumable (not a failure) */
} sb_status;

/* The *_MAX_ENUM values are never valid arguments: they make every int a value of the enum's type in C++
 * too, so that a caller passing a number the library does not know gets SB_ERR_ARGUMENT instead of
 * undefined behaviour (an out-of-range value of an enum without a fixed underlying type). */
typedef enum sb_device { SB_DEVICE_CPU = 0, SB_DEVICE_CUDA = 1, SB_DEVICE_MAX_ENUM = 0x7fffffff } sb_device;
typedef enum sb_pose { SB_POSE_FIXED = 0, SB_POSE_RAW = 1, SB_POSE_MAX_ENUM = 0x7fffffff } sb_pose;
typedef enum sb_text {
  SB_TEXT_BVH = 0,
  SB_TEXT_RAW_BVH = 1,
  SB_TEXT_CONTACTS_CSV = 2,
  SB_TEXT_MAX_ENUM = 0x7fffffff
} sb_text;

typedef struct sb_model sb_model;
typedef struct sb_result sb_result;

const char* sb_version(void);    /* "0.1.0" */
int sb_abi_version(void);        /* SKELBLEND_ABI_VERSION of the library */
const char* sb_last_error(void); /* "" when no call on this thread has failed */

/* ---- models -------------------------------------------------------------------------------------- */
/* settings: n_settings "NAME=VALUE" strings (the CLI's --set, §9 options only; may be NULL if 0). */
sb_status sb_model_open(const char* path, sb_device device, const char* const* settings, size_t n_settings,
                        sb_model** out);
/* A model file image of `size` bytes (copied); `name` (may be NULL) names it in messages and sidecars. */
sb_status sb_model_open_buffer(const void* data, size_t size, const char* name, sb_device device,
                               const char* const* settings, size_t n_settings, sb_model** out);
void sb_model_close(sb_model* model); /* NULL is ignored; results keep what they need */
/* The device given at open. SB_DEVICE_CUDA opens fail with SB_ERR_DEVICE in a build without CUDA or on a
 * machine without a usable GPU; on CUDA the generator runs on the GPU and results come back to the host. */
sb_status sb_model_device(const sb_model* model, sb_device* out);

sb_status sb_model_motion_count(const sb_model* model, int* out);
/* Strings returned by sb_model_* stay valid until sb_model_close. */
sb_status sb_model_motion_name(const sb_model* model, int motion, const char** out);
sb_status sb_model_find_motion(const sb_model* model, const char* name_or_index, int* out);
sb_status sb_model_motion_frames(const sb_model* model, int motion, int* out);
sb_status sb_model_frame_time(const sb_model* model, int motion, double* out);
/* The kept skeleton of a motion: joints in model order (parent < index, -1 for the root), offsets in
 * metres (3 doubles), source channel orders ("ZYX"), contact joints. */
sb_status sb_model_joint_count(const sb_model* model, int motion, int* out);
sb_status sb_model_joint(const sb_model* model, int motion, int joint, const char** name, int* parent, double offset[3],
                         const char** channel_order);
sb_status sb_model_contact_count(const sb_model* model, int motion, int* out);
sb_status sb_model_contact_joint(const sb_model* model, int motion, int contact, int* joint);

/* ---- requests ------------------------------------------------------------------------------------ */
/* map: the CLI's --map (grammar, inline JSON or a .json file); seed 0 is the CLI's default. */
sb_status sb_blend(const sb_model* model, const char* map, uint64_t seed, sb_result** out);
/* weights: frames x motions doubles, row-major, >= 0 (normalised per frame). */
sb_status sb_blend_weights(const sb_model* model, const double* weights, int64_t frames, uint64_t seed,
                           sb_result** out);
/* frames = 0: the clip's own length. */
sb_status sb_generate(const sb_model* model, int motion, int64_t frames, uint64_t seed, sb_result** out);
sb_status sb_reconstruct(const sb_model* model, int motion, sb_result** out);
void sb_result_free(sb_result* result); /* NULL is ignored */

/* ---- results ------------------------------------------------------------------------------------- */
sb_status sb_result_frames(const sb_result* r, int* out);
sb_status sb_result_joint_count(const sb_result* r, int* out); /* the skeleton of sb_result_skeleton_motion */
sb_status sb_result_contact_count(const sb_result* r, int* out);
sb_status sb_result_frame_time(const sb_result* r, double* out);
sb_status sb_result_skeleton_motion(const sb_result* r, int* out);
sb_status sb_result_foot_fixed(const sb_result* r, int* out);
/* Copies into out[capacity] (doubles); SB_ERR_ARGUMENT if capacity is smaller than needed:
 * quaternions frames*joints*4 (w, x, y, z), euler frames*joints*3 (degrees, source channel order),
 * root positions frames*3 (metres), contacts contacts*frames. */
sb_status sb_result_quaternions(const sb_result* r, sb_pose pose, double* out, size_t capacity);
sb_status sb_result_euler(const sb_result* r, sb_pose pose, double* out, size_t capacity);
sb_status sb_result_root_positions(const sb_result* r, sb_pose pose, double* out, size_t capacity);
sb_status sb_result_contacts(const sb_result* r, double* out, size_t capacity);
/* A text output: *size receives its length (without the NUL); it is copied NUL-terminated into buf when
 * buf is not NULL and capacity > length. Call with buf = NULL to learn the size. */
sb_status sb_result_text(const sb_result* r, sb_text which, char* buf, size_t capacity, size_t* size);
/* Atomic writes that replace existing files. The sidecar lists the given file names (raw may be NULL). */
sb_status sb_result_write_bvh(const sb_result* r, sb_pose pose, const char* path);
sb_status sb_result_write_contacts(const sb_result* r, const char* path);
sb_status sb_result_write_sidecar(const sb_result* r, const char* path, const char* bvh_file, const char* contacts_file,
                                  const char* raw_file);

/* ---- training ------------------------------------------------------------------------------------ */
/* One run of `skelblend train CLIPS -o OUTPUT`: create it for the model file to write, add clips and
 * settings, optionally a progress callback, then run it (on the calling thread). The outputs are OUTPUT
 * and OUTPUT.log.jsonl, checked before any work as the CLI checks them (an existing one is SB_ERR_IO
 * unless SB_TRAIN_FORCE or SB_TRAIN_RESUME); checkpoints are written atomically. */
typedef struct sb_training sb_training;

/* After every iteration. Pointers in it are valid during the call only. */
typedef struct sb_train_progress {
  int group, groups;             /* 1-based stage group, group count */
  int first_stage, last_stage;   /* the group's 1-based stages */
  int64_t iteration, iterations; /* iterations done in the group, per group */
  int64_t done;                  /* iterations done by this run (since its start or resume) */
  double fraction;               /* of the whole training done (by cost) */
  double eta_seconds;            /* estimated time left (< 0: not known yet) */
  double iterations_per_second;
  double critic, gp, adversarial, contact, reconstruction; /* the iteration's losses */
} sb_train_progress;
/* Return non-zero to cancel: the run stops after this iteration and saves a resumable model. */
typedef int (*sb_train_progress_fn)(const sb_train_progress* progress, void* user);
/* What the CLI prints on stderr: clip warnings (warning = 1), the memory estimate, the run's summary. */
typedef void (*sb_train_message_fn)(const char* text, int warning, void* user);

#define SB_TRAIN_FORCE 1u  /* replace OUTPUT and OUTPUT.log.jsonl (--force) */
#define SB_TRAIN_RESUME 2u /* continue the interrupted training stored in OUTPUT (--resume; no settings) */

sb_status sb_training_create(const char* output, sb_training** out);
void sb_training_free(sb_training* training); /* NULL is ignored; not while sb_training_run runs */
/* A clip: a path with the CLI's cut syntax, "walk.bvh@2s:8s" or "walk.bvh@60:240" (frames at 30 fps, the
 * end exclusive). Checked when added (SB_ERR_ARGUMENT); read by sb_training_run. */
sb_status sb_training_add_clip(sb_training* training, const char* clip);
/* "NAME=VALUE" as `--set` (iterations=300, seed=7, stages=2, ...; docs/options.md), applied in order after
 * the preset; checked when given (SB_ERR_ARGUMENT). */
sb_status sb_training_set(sb_training* training, const char* setting);
sb_status sb_training_set_preset(sb_training* training, const char* preset); /* paper (default) | quick | ganimator */
sb_status sb_training_set_device(sb_training* training, sb_device device);   /* default SB_DEVICE_CPU */
sb_status sb_training_set_flags(sb_training* training, unsigned flags);      /* SB_TRAIN_* or 0 */
/* A checkpoint every `minutes` too (default 5; 0: only after each stage group). */
sb_status sb_training_set_checkpoint_minutes(sb_training* training, double minutes);
/* Read clips leniently (non-zero; `--lenient`: a short last frame, a wrong Frames: count, with a warning). */
sb_status sb_training_set_lenient(sb_training* training, int lenient);
/* FBX / glTF / Collada clips: the skeleton and the take read from each (`--skeleton`, `--take`: a name as
 * `skelblend inspect` lists it, or a take's index); NULL or "" for the default (the largest skeleton, the
 * first take). A name no clip has is an error of sb_training_run (SB_ERR_IO, naming what the file has). */
sb_status sb_training_set_scene(sb_training* training, const char* skeleton, const char* take);
sb_status sb_training_set_progress(sb_training* training, sb_train_progress_fn fn, void* user);
sb_status sb_training_set_message(sb_training* training, sb_train_message_fn fn, void* user);
/* Trains: SB_OK when every group is trained (or resume found the model finished), SB_CANCELLED when a
 * progress callback or sb_training_cancel stopped it (the model is saved, resumable with SB_TRAIN_RESUME;
 * sb_last_error() says where), or the error. Once per handle. */
sb_status sb_training_run(sb_training* training);
/* From any thread, before or during sb_training_run: stop after the iteration under way. */
sb_status sb_training_cancel(sb_training* training);
/* Where the saved model stands: 1-based group and iterations done in it (groups + 1 and 0 when finished). */
sb_status sb_training_position(const sb_training* training, int* group, int64_t* iteration);

#ifdef __cplusplus
}
#endif
#endif
