// The decision state of every ego one worker serves: the model's decision rule (threshold, with
// hysteresis or k of the last n frames: core/model/decision.hpp) applied to each ego's
// probabilities in frame order, which holds because every ego maps to one worker. A model whose
// rule differs restarts every ego's state. Nodes of unregistered egos are kept for new ones, so
// after a warm-up no window and no new ego allocates. Owned by one worker thread.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/model/decision.hpp"

namespace lanecast::service {

class EgoDecisions {
 public:
  // The decision for `ego`'s newest window, whose probability is `p`, under `rule`.
  bool decide(std::int32_t ego, const core::DecisionRule& rule, double p);
  // The ego's stream ended: its state goes (its node is kept for another ego).
  void forget(std::int32_t ego);
  std::size_t egos() const { return states_.size(); }

 private:
  using Map = std::unordered_map<std::int32_t, core::DecisionState>;
  Map states_;
  std::vector<Map::node_type> spare_;
  core::DecisionRule rule_;
};

}  // namespace lanecast::service
