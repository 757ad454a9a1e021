/* train_example MODEL MAP OUT.bvh CLIP...: trains a quick model through the C API and blends with it.
 * The training is `skelblend train CLIP... -o MODEL --preset quick --iters 2 --set stages=2 --set
 * group_size=1 --set critic_steps=1 --force` (a tiny model, seconds on a CPU, same bytes as the CLI's),
 * with a progress line per iteration on stderr; then MAP is blended with the default seed into OUT.bvh,
 * the bytes of `skelblend blend MODEL --map MAP -o OUT.bvh`. Exit 0 on success, 1 on an error (the
 * library's message on stderr), 2 on a usage error. */
#include <skelblend/skelblend.h>
#include <stdio.h>

/* Called after every iteration; returning non-zero would cancel the run (the model is then saved,
 * resumable with SB_TRAIN_RESUME). */
static int on_progress(const sb_train_progress* p, void* user) {
  int* calls = (int*)user;
  ++*calls;
  fprintf(stderr, "group %d/%d it %lld/%lld: %.0f%% (critic %.4f, reconstruction %.4f)\n", p->group, p->groups,
          (long long)p->iteration, (long long)p->iterations, 100.0 * p->fraction, p->critic, p->reconstruction);
  return 0;
}

static int train(const char* model, int n_clips, char** clips, int* calls) {
  static const char* const settings[] = {"iterations=2", "stages=2", "group_size=1", "critic_steps=1"};
  sb_training* t = NULL;
  sb_status st = sb_training_create(model, &t);
  for (int i = 0; st == SB_OK && i < n_clips; ++i) st = sb_training_add_clip(t, clips[i]);
  if (st == SB_OK) st = sb_training_set_preset(t, "quick");
  for (size_t i = 0; st == SB_OK && i < sizeof settings / sizeof settings[0]; ++i) st = sb_training_set(t, settings[i]);
  if (st == SB_OK) st = sb_training_set_flags(t, SB_TRAIN_FORCE);
  if (st == SB_OK) st = sb_training_set_progress(t, on_progress, calls);
  if (st == SB_OK) st = sb_training_run(t);
  if (st != SB_OK) fprintf(stderr, "%s\n", sb_last_error());
  sb_training_free(t);
  return st == SB_OK;
}

int main(int argc, char** argv) {
  if (argc < 5) {
    fprintf(stderr, "usage: train_example MODEL MAP OUT.bvh CLIP...\n");
    return 2;
  }
  int calls = 0;
  if (!train(argv[1], argc - 4, argv + 4, &calls)) return 1;
  sb_model* model = NULL;
  sb_result* result = NULL;
  if (sb_model_open(argv[1], SB_DEVICE_CPU, NULL, 0, &model) != SB_OK ||
      sb_blend(model, argv[2], 0, &result) != SB_OK || sb_result_write_bvh(result, SB_POSE_FIXED, argv[3]) != SB_OK) {
    fprintf(stderr, "%s\n", sb_last_error());
    sb_result_free(result);
    sb_model_close(model);
    return 1;
  }
  int frames = 0;
  sb_result_frames(result, &frames);
  printf("trained %s in %d iterations; wrote %s: %d frames\n", argv[1], calls, argv[3], frames);
  sb_result_free(result);
  sb_model_close(model);
  return 0;
}
