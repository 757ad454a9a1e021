// The network configuration of a model (SPEC §3-6), derived from motion 0's skeleton, the settings, the
// motion count K and the stage count S: entity count, channels, id-map channels, neighbour lists,
// conditioned stages and modulation kind. Training builds its Gan from it, and loading a model file
// derives it again rather than reading it back (docs/checkpoint-format.md, format 2), so a file cannot
// carry a network that disagrees with its own skeleton and options. Checked by
// tests/model/test_model_file.cpp (a format-1 file, which stored it, loads to the same model).
#pragma once
#include <cstdint>

#include "io/motion.h"
#include "model/net/gan.h"
#include "model/config/settings.h"

namespace sb::model {

GanConfig network_config(const io::Skeleton& skeleton, const Settings& settings, int64_t K, int S);

}  // namespace sb::model
