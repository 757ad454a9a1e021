// The network configuration derived from skeleton and settings (model/net/network_config.h).
#include "model/net/network_config.h"

#include "model/infer/idmap.h"
#include "model/net/topology.h"

namespace sb::model {

GanConfig network_config(const io::Skeleton& sk, const Settings& st, int64_t K, int S) {
  GanConfig cfg;
  cfg.entities = sk.num_entities();
  cfg.channels = sk.num_channels();
  cfg.stages = S;
  cfg.neighbours = neighbour_lists(sk.parents, sk.contacts, st.topology());
  cfg.map_channels = map_channels(st.id_encoding_for(K), K, cfg.entities, cfg.channels);
  cfg.conditioned.assign(static_cast<size_t>(S), false);
  for (int64_t s : st.conditioned_stages(S)) cfg.conditioned[static_cast<size_t>(s - 1)] = true;
  cfg.settings = st;
  return cfg;
}

}  // namespace sb::model
