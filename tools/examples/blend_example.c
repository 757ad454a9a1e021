/* blend_example MODEL MAP OUT.bvh [SEED]: one blend through the C API, written as a BVH. With the
 * default seed (0) it writes the bytes of `skelblend blend MODEL --map MAP -o OUT.bvh`.
 * Exit 0 on success, 1 on an error (the library's message on stderr), 2 on a usage error. */
#include <skelblend/skelblend.h>
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    fprintf(stderr, "usage: blend_example MODEL MAP OUT.bvh [SEED]\n");
    return 2;
  }
  const uint64_t seed = argc == 5 ? strtoull(argv[4], NULL, 10) : 0;
  sb_model* model = NULL;
  sb_result* result = NULL;
  if (sb_model_open(argv[1], SB_DEVICE_CPU, NULL, 0, &model) != SB_OK ||
      sb_blend(model, argv[2], seed, &result) != SB_OK ||
      sb_result_write_bvh(result, SB_POSE_FIXED, argv[3]) != SB_OK) {
    fprintf(stderr, "%s\n", sb_last_error());
    sb_result_free(result);
    sb_model_close(model);
    return 1;
  }
  int frames = 0, joints = 0;
  sb_result_frames(result, &frames);
  sb_result_joint_count(result, &joints);
  printf("wrote %s: %d frames, %d model joints (skelblend %s)\n", argv[3], frames, joints, sb_version());
  sb_result_free(result);
  sb_model_close(model);
  return 0;
}
