// The command-line options that describe a feature spec, shared by samples, train and evaluate.
#pragma once

#include <vector>

#include "cli/args.hpp"
#include "core/features/feature_spec.hpp"
#include "core/features/features.hpp"

namespace lanecast::cli {

// --features PRESET, --frames N, --window-end at_crossing|before_crossing, --horizon S, --mask,
// --roles-from recorded|computed, --quantities dp,dv,..., --ego lane_offset,vy,...
void append_spec_options(std::vector<OptionSpec>& options);
core::Result<core::FeatureSpec> spec_from_args(const Args& args);
core::Result<core::RoleSource> role_source_from_args(const Args& args);

}  // namespace lanecast::cli
