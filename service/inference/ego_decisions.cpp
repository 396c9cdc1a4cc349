#include "service/inference/ego_decisions.hpp"

namespace lanecast::service {

bool EgoDecisions::decide(std::int32_t ego, const core::DecisionRule& rule, double p) {
  if (!(rule == rule_)) {
    for (auto& [id, state] : states_) state.reset();
    rule_ = rule;
  }
  auto it = states_.find(ego);
  if (it == states_.end()) {
    if (spare_.empty()) {
      it = states_.emplace(ego, core::DecisionState()).first;
    } else {
      Map::node_type node = std::move(spare_.back());
      spare_.pop_back();
      node.key() = ego;
      node.mapped().reset();
      it = states_.insert(std::move(node)).position;
    }
  }
  return it->second.update(rule, p);
}

void EgoDecisions::forget(std::int32_t ego) {
  Map::node_type node = states_.extract(ego);
  if (!node.empty()) spare_.push_back(std::move(node));
}

}  // namespace lanecast::service
