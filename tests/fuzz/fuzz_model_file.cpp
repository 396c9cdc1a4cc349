// libFuzzer target: model files (core::model_from_text, then Model::create, which checks the
// weights' shapes and replays the file's own test vectors). Any input must end in a model or a
// Status, never a crash, a hang or undefined behaviour; a model that loads gives finite
// probabilities in [0, 1] for a window of zeros.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "core/model/model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  lanecast::core::Result<lanecast::core::ModelDefinition> definition =
      lanecast::core::model_from_text(text);
  if (!definition) return 0;
  auto model = lanecast::core::Model::create(std::move(definition.value()));
  if (!model) return 0;
  const lanecast::core::Model& m = *model.value();
  std::vector<float> window(static_cast<std::size_t>(m.spec().features_per_window()), 0.0F);
  lanecast::core::LstmWorkspace workspace = m.make_workspace(1);
  std::vector<float> out(static_cast<std::size_t>(m.num_outputs()));
  m.predict(window.data(), 1, workspace, out.data());
  const float p = m.change_probability(out.data());
  if (!(std::isfinite(p) && p >= 0.0F && p <= 1.0F)) std::abort();
  return 0;
}
