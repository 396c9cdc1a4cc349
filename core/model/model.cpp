#include "core/model/model.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "core/data/file_read.hpp"
#include "core/data/highd_io.hpp"

namespace lanecast::core {

using nlohmann::json;

namespace {

// ---------------------------------------------------------------------------------------------
// Typed access to a JSON document, with errors that name the path ("layers[1].w_hh") and what
// was expected there.

std::string type_of(const json& j) { return j.type_name(); }

Status expected(const std::string& path, const std::string& what, const json* got) {
  std::string message = path + ": expected " + what;
  if (got == nullptr) {
    message += ", but it is missing";
  } else {
    message += ", got " + type_of(*got);
  }
  return Status::parse_error(message);
}

Result<const json*> member(const json& object, const std::string& path, const char* key) {
  const std::string p = path.empty() ? key : path + "." + key;
  const auto it = object.find(key);
  if (it == object.end()) return Status::parse_error(p + ": missing");
  return &*it;
}

Status read_string(const json& object, const std::string& path, const char* key, std::string& out) {
  Result<const json*> m = member(object, path, key);
  if (!m) return m.status();
  if (!(*m)->is_string()) return expected(path.empty() ? key : path + "." + key, "a string", *m);
  out = (*m)->get<std::string>();
  return Status::ok();
}

Status read_number(const json& object, const std::string& path, const char* key, double& out) {
  Result<const json*> m = member(object, path, key);
  if (!m) return m.status();
  const std::string p = path.empty() ? key : path + "." + key;
  if (!(*m)->is_number()) return expected(p, "a number", *m);
  out = (*m)->get<double>();
  if (!std::isfinite(out)) return Status::parse_error(p + ": expected a finite number");
  return Status::ok();
}

Status read_int(const json& object, const std::string& path, const char* key, int& out) {
  Result<const json*> m = member(object, path, key);
  if (!m) return m.status();
  const std::string p = path.empty() ? key : path + "." + key;
  if (!(*m)->is_number_integer()) return expected(p, "an integer", *m);
  const auto v = (*m)->get<long long>();
  if (v < -1000000000LL || v > 1000000000LL)
    return Status::parse_error(p + ": integer out of range");
  out = static_cast<int>(v);
  return Status::ok();
}

Status read_vector(const json& j, const std::string& path, Eigen::VectorXf& out) {
  if (!j.is_array()) return expected(path, "an array of numbers", &j);
  out.resize(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) {
    if (!j[i].is_number()) return expected(path + "[" + std::to_string(i) + "]", "a number", &j[i]);
    const double v = j[i].get<double>();
    if (!std::isfinite(v) || std::abs(v) > 3.0e38) {
      return Status::parse_error(path + "[" + std::to_string(i) + "]: expected a finite float");
    }
    out(static_cast<Eigen::Index>(i)) = static_cast<float>(v);
  }
  return Status::ok();
}

// A matrix is an array of rows.
Status read_matrix(const json& j, const std::string& path, Eigen::MatrixXf& out) {
  if (!j.is_array() || j.empty() || !j[0].is_array()) {
    return expected(path, "a non-empty array of rows", &j);
  }
  const auto rows = static_cast<Eigen::Index>(j.size());
  const auto cols = static_cast<Eigen::Index>(j[0].size());
  out.resize(rows, cols);
  Eigen::VectorXf row;
  for (Eigen::Index r = 0; r < rows; ++r) {
    const std::string p = path + "[" + std::to_string(r) + "]";
    LANECAST_RETURN_IF_ERROR(read_vector(j[static_cast<std::size_t>(r)], p, row));
    if (row.size() != cols) {
      return Status::parse_error(p + ": expected " + std::to_string(cols) +
                                 " values like row 0, got " + std::to_string(row.size()));
    }
    out.row(r) = row.transpose();
  }
  return Status::ok();
}

Status check_matrix_shape(const Eigen::MatrixXf& m, Eigen::Index rows, Eigen::Index cols,
                          const std::string& path) {
  if (m.rows() != rows || m.cols() != cols) {
    return Status::parse_error(path + ": expected " + std::to_string(rows) + "x" +
                               std::to_string(cols) + ", got " + std::to_string(m.rows()) + "x" +
                               std::to_string(m.cols()));
  }
  return Status::ok();
}

// The shortest decimal that reads back to the same float (at most 9 digits), as a JSON number.
json float_to_json(float v) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, v);
  double d = 0.0;
  std::from_chars(buffer, r.ptr, d);
  return d;
}

json matrix_to_json(const Eigen::MatrixXf& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(float_to_json(m(r, c)));
    rows.push_back(std::move(row));
  }
  return rows;
}

json vector_to_json(const Eigen::VectorXf& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(float_to_json(v(i)));
  return out;
}

// A SAX handler that keeps the parser's error message (nlohmann's non-throwing parse drops it).
struct ErrorSax : json::json_sax_t {
  std::string message;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
    message = e.what();
    return false;
  }
};

Status read_spec(const json& j, const std::string& path, FeatureSpec& spec) {
  if (!j.is_object()) return expected(path, "an object", &j);
  LANECAST_RETURN_IF_ERROR(read_string(j, path, "preset", spec.preset));
  auto read_names = [&](const char* key, auto parse, auto& out, const char* what) -> Status {
    Result<const json*> m = member(j, path, key);
    if (!m) return m.status();
    const std::string p = path + "." + key;
    if (!(*m)->is_array()) return expected(p, "an array", *m);
    out.clear();
    for (std::size_t i = 0; i < (*m)->size(); ++i) {
      const json& e = (**m)[i];
      const std::string ep = p + "[" + std::to_string(i) + "]";
      if (!e.is_string()) return expected(ep, what, &e);
      typename std::remove_reference_t<decltype(out)>::value_type v{};
      if (!parse(e.template get<std::string>(), v)) {
        return Status::parse_error(ep + ": expected " + what + ", got '" +
                                   e.template get<std::string>() + "'");
      }
      out.push_back(v);
    }
    return Status::ok();
  };
  LANECAST_RETURN_IF_ERROR(
      read_names("roles", parse_role, spec.roles, "a role (LA, LP, PV, RP, RA, RF, FV, LF)"));
  LANECAST_RETURN_IF_ERROR(read_names("quantities", parse_quantity, spec.quantities,
                                      "a quantity (dp, dv, da, dx, dy, dvx, dvy, dax, day)"));
  LANECAST_RETURN_IF_ERROR(read_names("ego", parse_ego_quantity, spec.ego_quantities,
                                      "an ego quantity (lane_offset, vy, ay)"));
  LANECAST_RETURN_IF_ERROR(read_int(j, path, "frames", spec.frames));
  if (j.contains("frame_stride")) {
    LANECAST_RETURN_IF_ERROR(read_int(j, path, "frame_stride", spec.frame_stride));
  }
  if (j.contains("pad_history")) {
    if (!j["pad_history"].is_boolean())
      return Status::parse_error(path + ".pad_history: expected true or false");
    spec.pad_history = j["pad_history"].get<bool>();
  }
  std::string name;
  LANECAST_RETURN_IF_ERROR(read_string(j, path, "missing", name));
  if (!parse_missing_encoding(name, spec.missing)) {
    return Status::parse_error(path + ".missing: expected 'zeros' or 'mask', got '" + name + "'");
  }
  LANECAST_RETURN_IF_ERROR(read_string(j, path, "window_end", name));
  if (!parse_window_end(name, spec.window_end)) {
    return Status::parse_error(
        path + ".window_end: expected 'at_crossing' or 'before_crossing', got '" + name + "'");
  }
  LANECAST_RETURN_IF_ERROR(read_number(j, path, "horizon_s", spec.horizon_s));
  return spec.validate().with_context(path);
}

json spec_to_json(const FeatureSpec& spec) {
  json roles = json::array();
  for (Role r : spec.roles) roles.push_back(std::string(role_name(r)));
  json quantities = json::array();
  for (Quantity q : spec.quantities) quantities.push_back(std::string(quantity_name(q)));
  json ego = json::array();
  for (EgoQuantity q : spec.ego_quantities) ego.push_back(std::string(ego_quantity_name(q)));
  json j = {{"preset", spec.preset},
            {"roles", roles},
            {"quantities", quantities},
            {"ego", ego},
            {"frames", spec.frames},
            {"missing", std::string(missing_encoding_name(spec.missing))},
            {"window_end", std::string(window_end_name(spec.window_end))},
            {"horizon_s", spec.horizon_s}};
  if (spec.frame_stride != 1) j["frame_stride"] = spec.frame_stride;  // version-1 files had none
  if (spec.pad_history) j["pad_history"] = true;                      // files before it had none
  return j;
}

// The decision rule: a threshold, and optionally a lower one to end an alarm, k of the last n
// frames to start one and the frames below it that end one (absent fields give the plain
// threshold of version-1 files).
Status read_decision(const json& j, DecisionRule& rule) {
  LANECAST_RETURN_IF_ERROR(read_number(j, "decision", "threshold", rule.on_threshold));
  rule.off_threshold = rule.on_threshold;
  if (j.contains("off_threshold")) {
    LANECAST_RETURN_IF_ERROR(read_number(j, "decision", "off_threshold", rule.off_threshold));
  }
  if (j.contains("k") || j.contains("n")) {
    LANECAST_RETURN_IF_ERROR(read_int(j, "decision", "k", rule.k));
    LANECAST_RETURN_IF_ERROR(read_int(j, "decision", "n", rule.n));
  }
  if (j.contains("release")) {
    LANECAST_RETURN_IF_ERROR(read_int(j, "decision", "release", rule.release));
  }
  if (const Status s = rule.validate(); !s.is_ok()) return Status::parse_error(s.message());
  return Status::ok();
}

json decision_to_json(const DecisionRule& rule, bool binary) {
  json j = {{"classes", binary ? json{"keep", "change"} : json{"keep", "left", "right"}},
            {"threshold", rule.on_threshold}};
  if (!rule.is_plain_threshold()) {
    j["off_threshold"] = rule.off_threshold;
    j["k"] = rule.k;
    j["n"] = rule.n;
  }
  if (rule.release != 1) j["release"] = rule.release;  // files before it had none
  return j;
}

// A string member that must be `wanted` (the layer conventions lanecast reads).
Status require_string(const json& layer, const std::string& p, const char* key,
                      const char* wanted) {
  std::string value;
  LANECAST_RETURN_IF_ERROR(read_string(layer, p, key, value));
  if (value != wanted) {
    return Status::parse_error(p + "." + key + ": expected '" + wanted + "', got '" + value + "'");
  }
  return Status::ok();
}

// layers[i] as an LSTM layer: `h` its units (the first sets them, the others must match),
// `inputs` the columns of w_ih, `activation` the cell activation all layers share.
Status read_lstm_layer(const json& layer, const std::string& p, bool first, Eigen::Index inputs,
                       Eigen::Index& h, std::optional<Activation>& activation,
                       LstmLayerWeights& w) {
  int units = 0;
  LANECAST_RETURN_IF_ERROR(read_int(layer, p, "units", units));
  if (units < 1 || units > 4096)
    return Status::parse_error(p + ".units: expected 1..4096, got " + std::to_string(units));
  if (!first && units != h)
    return Status::parse_error(p + ".units: expected " + std::to_string(h) + " like layers[0]");
  h = units;
  LANECAST_RETURN_IF_ERROR(require_string(layer, p, "gate_order", "ifgo"));
  LANECAST_RETURN_IF_ERROR(require_string(layer, p, "recurrent_activation", "sigmoid"));
  std::string act_name;
  LANECAST_RETURN_IF_ERROR(read_string(layer, p, "activation", act_name));
  Activation act{};
  if (!parse_activation(act_name, act))
    return Status::parse_error(p + ".activation: expected 'tanh' or 'relu', got '" + act_name +
                               "'");
  if (activation && *activation != act)
    return Status::parse_error(p + ".activation: expected the same activation as layers[0]");
  activation = act;
  Result<const json*> m = member(layer, p, "w_ih");
  if (!m) return m.status();
  LANECAST_RETURN_IF_ERROR(read_matrix(**m, p + ".w_ih", w.w_ih));
  LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w_ih, 4 * h, first ? inputs : h, p + ".w_ih"));
  m = member(layer, p, "w_hh");
  if (!m) return m.status();
  LANECAST_RETURN_IF_ERROR(read_matrix(**m, p + ".w_hh", w.w_hh));
  LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w_hh, 4 * h, h, p + ".w_hh"));
  m = member(layer, p, "bias");
  if (!m) return m.status();
  LANECAST_RETURN_IF_ERROR(read_vector(**m, p + ".bias", w.bias));
  if (w.bias.size() != 4 * h)
    return Status::parse_error(p + ".bias: expected " + std::to_string(4 * h) + " values, got " +
                               std::to_string(w.bias.size()));
  return Status::ok();
}

// The output layer's activation with the seconds to the crossing: softmax over its first three
// outputs, the fourth linear.
constexpr std::string_view kSoftmaxAndTime = "softmax+linear";

// The head's two dense layers: `hidden` (relu, on the last LSTM step) or the output (sigmoid for
// keep/change, softmax for keep/left/right, softmax+linear with the seconds to the crossing),
// which sets the network's output kind.
Status read_dense_layer(const json& layer, const std::string& p, bool hidden, Eigen::Index h,
                        LstmNetwork& net) {
  std::string act;
  LANECAST_RETURN_IF_ERROR(read_string(layer, p, "activation", act));
  DenseWeights w;
  Result<const json*> m = member(layer, p, "w");
  if (!m) return m.status();
  LANECAST_RETURN_IF_ERROR(read_matrix(**m, p + ".w", w.w));
  m = member(layer, p, "bias");
  if (!m) return m.status();
  LANECAST_RETURN_IF_ERROR(read_vector(**m, p + ".bias", w.bias));
  if (hidden) {
    if (act != "relu")
      return Status::parse_error(p + ".activation: expected 'relu', got '" + act + "'");
    LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w, w.w.rows(), h, p + ".w"));
    net.dense = std::move(w);
    return Status::ok();
  }
  const Eigen::Index d = net.dense.w.rows();
  if (act == "sigmoid") {
    net.output_kind = OutputKind::kBinary;
    LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w, 1, d, p + ".w"));
  } else if (act == "softmax") {
    net.output_kind = OutputKind::kThreeClass;
    LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w, 3, d, p + ".w"));
  } else if (act == kSoftmaxAndTime) {
    net.output_kind = OutputKind::kThreeClassTime;
    LANECAST_RETURN_IF_ERROR(check_matrix_shape(w.w, 4, d, p + ".w"));
  } else {
    return Status::parse_error(p +
                               ".activation: expected 'sigmoid' (keep/change), 'softmax' "
                               "(keep/left/right) or 'softmax+linear' (keep/left/right and the "
                               "seconds to the crossing), got '" +
                               act + "'");
  }
  net.output = std::move(w);
  return Status::ok();
}

Status read_layers(const json& root, ModelDefinition& def) {
  Result<const json*> layers_json = member(root, "", "layers");
  if (!layers_json) return layers_json.status();
  const json& layers = **layers_json;
  if (!layers.is_array() || layers.size() < 3) {
    return expected("layers", "an array of LSTM layers followed by two dense layers", &layers);
  }
  LstmNetwork& net = def.network;
  net.lstm.clear();
  Eigen::Index h = 0;
  std::optional<Activation> cell_activation;
  const std::size_t n = layers.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::string p = "layers[" + std::to_string(i) + "]";
    const json& layer = layers[i];
    if (!layer.is_object()) return expected(p, "an object", &layer);
    std::string type;
    LANECAST_RETURN_IF_ERROR(read_string(layer, p, "type", type));
    if (i + 2 < n) {
      if (type != "lstm")
        return Status::parse_error(
            p + ".type: expected 'lstm' (the last two layers are dense), got '" + type + "'");
      LstmLayerWeights w;
      LANECAST_RETURN_IF_ERROR(
          read_lstm_layer(layer, p, i == 0, def.spec.features_per_frame(), h, cell_activation, w));
      net.lstm.push_back(std::move(w));
      continue;
    }
    if (type != "dense")
      return Status::parse_error(p + ".type: expected 'dense', got '" + type + "'");
    if (h == 0)
      return Status::parse_error(
          "layers: expected at least one LSTM layer before the dense layers");
    LANECAST_RETURN_IF_ERROR(read_dense_layer(layer, p, i + 2 == n, h, net));
  }
  net.cell_activation = cell_activation.value_or(Activation::kTanh);
  return net.validate().with_context("layers");
}

Status read_vectors(const json& root, ModelDefinition& def) {
  Result<const json*> tv = member(root, "", "test_vectors");
  if (!tv) return tv.status();
  const json& j = **tv;
  if (!j.is_object()) return expected("test_vectors", "an object", &j);
  LANECAST_RETURN_IF_ERROR(read_number(j, "test_vectors", "tolerance", def.test_vectors.tolerance));
  if (!(def.test_vectors.tolerance > 0.0) || def.test_vectors.tolerance > 1e-2) {
    return Status::parse_error("test_vectors.tolerance: expected a value in (0, 0.01]");
  }
  Result<const json*> inputs = member(j, "test_vectors", "inputs");
  if (!inputs) return inputs.status();
  Result<const json*> outputs = member(j, "test_vectors", "outputs");
  if (!outputs) return outputs.status();
  if (!(*inputs)->is_array() || (*inputs)->empty())
    return expected("test_vectors.inputs", "a non-empty array", *inputs);
  if (!(*outputs)->is_array() || (*outputs)->size() != (*inputs)->size()) {
    return expected("test_vectors.outputs", "an array as long as test_vectors.inputs", *outputs);
  }
  const auto window = static_cast<Eigen::Index>(def.spec.features_per_window());
  const Eigen::Index k = def.network.num_outputs();
  def.test_vectors.inputs.clear();
  def.test_vectors.outputs.clear();
  Eigen::VectorXf v;
  for (std::size_t i = 0; i < (*inputs)->size(); ++i) {
    const std::string pi = "test_vectors.inputs[" + std::to_string(i) + "]";
    LANECAST_RETURN_IF_ERROR(read_vector((**inputs)[i], pi, v));
    if (v.size() != window)
      return Status::parse_error(pi + ": expected " + std::to_string(window) +
                                 " values (frames x features), got " + std::to_string(v.size()));
    def.test_vectors.inputs.emplace_back(v.data(), v.data() + v.size());
    const std::string po = "test_vectors.outputs[" + std::to_string(i) + "]";
    LANECAST_RETURN_IF_ERROR(read_vector((**outputs)[i], po, v));
    if (v.size() != k)
      return Status::parse_error(po + ": expected " + std::to_string(k) + " values, got " +
                                 std::to_string(v.size()));
    def.test_vectors.outputs.emplace_back(v.data(), v.data() + v.size());
  }
  return Status::ok();
}

}  // namespace

// -----------------------------------------------------------------------------------------------

LstmNetwork fold_normalisation(const LstmNetwork& network, const Normalisation& normalisation) {
  // x_norm = (x - mean) / std, so W x_norm + b = (W diag(1/std)) x + (b - W (mean / std)).
  LstmNetwork folded = network;
  LstmLayerWeights& first = folded.lstm.front();
  const Eigen::ArrayXf inv_std = normalisation.std.array().inverse();
  const Eigen::VectorXf shift = (normalisation.mean.array() * inv_std).matrix();
  first.bias -= first.w_ih * shift;
  first.w_ih = first.w_ih * inv_std.matrix().asDiagonal();
  return folded;
}

namespace {
std::string sensing_named_by(const json& provenance) {
  const auto sensing = provenance.find("sensing");
  if (sensing == provenance.end() || !sensing->is_object()) return "";
  const auto profile = sensing->find("profile");
  return profile != sensing->end() && profile->is_string() ? profile->get<std::string>() : "";
}
}  // namespace

Model::Model(ModelDefinition definition)
    : definition_(std::move(definition)),
      trained_sensing_(sensing_named_by(definition_.provenance)),
      folded_(fold_normalisation(definition_.network, definition_.normalisation)),
      panels_(pack_for_small_batches(folded_)),
      bf16_(pack_for_bf16(folded_)),
      int8_(pack_for_int8(folded_)) {}

Result<std::shared_ptr<const Model>> Model::create(ModelDefinition definition) {
  if (definition.name.empty()) return Status::invalid_argument("name: expected a non-empty string");
  LANECAST_RETURN_IF_ERROR(definition.spec.validate().with_context("features"));
  LANECAST_RETURN_IF_ERROR(definition.network.validate().with_context("layers"));
  const Eigen::Index f = definition.spec.features_per_frame();
  if (definition.network.input_size() != f) {
    return Status::invalid_argument("layers[0].w_ih: the feature spec gives " + std::to_string(f) +
                                    " features per frame, the network takes " +
                                    std::to_string(definition.network.input_size()));
  }
  const Normalisation& norm = definition.normalisation;
  if (norm.mean.size() != f || norm.std.size() != f) {
    return Status::invalid_argument("normalisation: expected " + std::to_string(f) +
                                    " means and standard deviations");
  }
  if (!norm.mean.allFinite() || !norm.std.allFinite() || (norm.std.array() <= 0.0F).any()) {
    return Status::invalid_argument(
        "normalisation: expected finite means and positive standard deviations");
  }
  LANECAST_RETURN_IF_ERROR(definition.decision.validate());
  std::shared_ptr<const Model> model(new Model(std::move(definition)));
  // Replay the test vectors.
  const TestVectors& tv = model->definition_.test_vectors;
  if (tv.inputs.empty())
    return Status::invalid_argument("test_vectors: expected at least one vector");
  const auto batch = static_cast<Eigen::Index>(tv.inputs.size());
  const auto window = static_cast<std::size_t>(model->spec().features_per_window());
  const auto k = static_cast<std::size_t>(model->num_outputs());
  std::vector<float> inputs;
  for (std::size_t i = 0; i < tv.inputs.size(); ++i) {
    if (tv.inputs[i].size() != window || tv.outputs[i].size() != k) {
      return Status::invalid_argument("test_vectors[" + std::to_string(i) + "]: wrong size");
    }
    inputs.insert(inputs.end(), tv.inputs[i].begin(), tv.inputs[i].end());
  }
  std::vector<float> outputs(static_cast<std::size_t>(batch) * k);
  LstmWorkspace ws = model->make_workspace(batch);
  model->predict(inputs.data(), batch, ws, outputs.data());
  for (std::size_t i = 0; i < tv.inputs.size(); ++i) {
    for (std::size_t c = 0; c < k; ++c) {
      const auto got = static_cast<double>(outputs[i * k + c]);
      const auto want = static_cast<double>(tv.outputs[i][c]);
      if (!(std::abs(got - want) <= tv.tolerance)) {
        return Status::failed_precondition(
            "test_vectors.outputs[" + std::to_string(i) + "][" + std::to_string(c) +
            "]: the model computes " + std::to_string(got) + ", the file expects " +
            std::to_string(want) + " (tolerance " + std::to_string(tv.tolerance) + ")");
      }
    }
  }
  return model;
}

void Model::predict(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
                    float* probabilities) const {
  lstm_forward(folded_, definition_.spec.frames, raw_windows, batch, workspace, probabilities,
               panels_ ? &*panels_ : nullptr);
}

bool Model::predict_bf16(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
                         float* probabilities, float refine_band, Eigen::Index* recomputed) const {
  if (!bf16_) return false;
  const Eigen::Index n =
      lstm_forward_bf16(folded_, *bf16_, definition_.spec.frames, raw_windows, batch, workspace,
                        probabilities, refine_band, panels_ ? &*panels_ : nullptr);
  if (recomputed != nullptr) *recomputed = n;
  return true;
}

bool Model::predict_int8(const float* raw_windows, Eigen::Index batch, LstmWorkspace& workspace,
                         float* probabilities, float refine_band, Eigen::Index* recomputed) const {
  if (!int8_) return false;
  const Eigen::Index n =
      lstm_forward_int8(folded_, *int8_, definition_.spec.frames, raw_windows, batch, workspace,
                        probabilities, refine_band, panels_ ? &*panels_ : nullptr);
  if (recomputed != nullptr) *recomputed = n;
  return true;
}

float Model::change_probability(const float* output_row) const {
  return definition_.network.output_kind == OutputKind::kBinary ? output_row[0]
                                                                : 1.0F - output_row[0];
}

float Model::seconds_to_crossing(const float* output_row) const {
  if (!definition_.network.has_time_output()) return std::numeric_limits<float>::quiet_NaN();
  return std::max(output_row[kTimeOutput], 0.0F);
}

LstmWorkspace Model::make_workspace(Eigen::Index max_batch) const {
  LstmWorkspace ws;
  ws.reserve(folded_, definition_.spec.frames, max_batch);
  return ws;
}

json model_to_json(const ModelDefinition& def) {
  const LstmNetwork& net = def.network;
  json layers = json::array();
  for (const LstmLayerWeights& l : net.lstm) {
    layers.push_back({{"type", "lstm"},
                      {"units", net.hidden_size()},
                      {"gate_order", "ifgo"},
                      {"recurrent_activation", "sigmoid"},
                      {"activation", std::string(activation_name(net.cell_activation))},
                      {"w_ih", matrix_to_json(l.w_ih)},
                      {"w_hh", matrix_to_json(l.w_hh)},
                      {"bias", vector_to_json(l.bias)}});
  }
  layers.push_back({{"type", "dense"},
                    {"activation", "relu"},
                    {"w", matrix_to_json(net.dense.w)},
                    {"bias", vector_to_json(net.dense.bias)}});
  const bool binary = net.output_kind == OutputKind::kBinary;
  const std::string output_activation = binary                  ? "sigmoid"
                                        : net.has_time_output() ? std::string(kSoftmaxAndTime)
                                                                : "softmax";
  layers.push_back({{"type", "dense"},
                    {"activation", output_activation},
                    {"w", matrix_to_json(net.output.w)},
                    {"bias", vector_to_json(net.output.bias)}});
  json inputs = json::array();
  json outputs = json::array();
  auto floats = [](const std::vector<float>& v) {
    json out = json::array();
    for (float x : v) out.push_back(float_to_json(x));
    return out;
  };
  for (std::size_t i = 0; i < def.test_vectors.inputs.size(); ++i) {
    inputs.push_back(floats(def.test_vectors.inputs[i]));
    outputs.push_back(floats(def.test_vectors.outputs[i]));
  }
  return {{"format", std::string(kModelFormat)},
          {"format_version", kModelFormatVersion},
          {"name", def.name},
          {"version", def.version},
          {"features", spec_to_json(def.spec)},
          {"normalisation",
           {{"mean", vector_to_json(def.normalisation.mean)},
            {"std", vector_to_json(def.normalisation.std)}}},
          {"layers", layers},
          {"decision", decision_to_json(def.decision, binary)},
          {"provenance", def.provenance},
          {"metrics", def.metrics},
          {"test_vectors",
           {{"tolerance", def.test_vectors.tolerance}, {"inputs", inputs}, {"outputs", outputs}}}};
}

std::string model_to_text(const ModelDefinition& definition) {
  return model_to_json(definition).dump(1) + "\n";
}

Result<ModelDefinition> model_from_text(std::string_view text, const std::atomic<bool>* cancel) {
  // Nothing parses a tree deeper than a model's own (copying one recurses).
  LANECAST_RETURN_IF_ERROR(check_json_depth(text));
  json root;
  if (cancel == nullptr) {
    root = json::parse(text, nullptr, /*allow_exceptions=*/false);
  } else {
    // The parser's callback sees every value (~5% slower than without one); an exception is the
    // only way out of it mid-parse, and it unwinds the partial tree.
    struct Cancelled {};
    const json::parser_callback_t check = [cancel](int, json::parse_event_t, json&) {
      if (cancel->load(std::memory_order_relaxed)) throw Cancelled{};
      return true;
    };
    try {
      root = json::parse(text, check, /*allow_exceptions=*/false);
    } catch (const Cancelled&) {
      return Status::cancelled("the model file's parse was cancelled");
    }
  }
  if (root.is_discarded()) {
    ErrorSax sax;
    json::sax_parse(text, &sax);
    return Status::parse_error("not valid JSON: " + sax.message);
  }
  if (!root.is_object()) return expected("(root)", "an object", &root);
  ModelDefinition def;
  std::string format;
  LANECAST_RETURN_IF_ERROR(read_string(root, "", "format", format));
  if (format != kModelFormat) {
    return Status::parse_error("format: expected '" + std::string(kModelFormat) + "', got '" +
                               format + "'");
  }
  int version = 0;
  LANECAST_RETURN_IF_ERROR(read_int(root, "", "format_version", version));
  if (version != kModelFormatVersion) {
    return Status::parse_error("format_version: this lanecast reads version " +
                               std::to_string(kModelFormatVersion) + ", got " +
                               std::to_string(version));
  }
  LANECAST_RETURN_IF_ERROR(read_string(root, "", "name", def.name));
  LANECAST_RETURN_IF_ERROR(read_string(root, "", "version", def.version));
  Result<const json*> features = member(root, "", "features");
  if (!features) return features.status();
  LANECAST_RETURN_IF_ERROR(read_spec(**features, "features", def.spec));

  Result<const json*> norm = member(root, "", "normalisation");
  if (!norm) return norm.status();
  if (!(*norm)->is_object()) return expected("normalisation", "an object", *norm);
  Result<const json*> mean = member(**norm, "normalisation", "mean");
  if (!mean) return mean.status();
  LANECAST_RETURN_IF_ERROR(read_vector(**mean, "normalisation.mean", def.normalisation.mean));
  Result<const json*> sd = member(**norm, "normalisation", "std");
  if (!sd) return sd.status();
  LANECAST_RETURN_IF_ERROR(read_vector(**sd, "normalisation.std", def.normalisation.std));
  const Eigen::Index f = def.spec.features_per_frame();
  if (def.normalisation.mean.size() != f || def.normalisation.std.size() != f) {
    return Status::parse_error("normalisation: expected " + std::to_string(f) +
                               " values in mean and std (one per feature of a frame)");
  }
  if ((def.normalisation.std.array() <= 0.0F).any()) {
    return Status::parse_error("normalisation.std: expected positive values");
  }

  LANECAST_RETURN_IF_ERROR(read_layers(root, def));

  Result<const json*> decision = member(root, "", "decision");
  if (!decision) return decision.status();
  if (!(*decision)->is_object()) return expected("decision", "an object", *decision);
  LANECAST_RETURN_IF_ERROR(read_decision(**decision, def.decision));
  for (const char* key : {"provenance", "metrics"}) {
    Result<const json*> m = member(root, "", key);
    if (!m) return m.status();
    if (!(*m)->is_object()) return expected(key, "an object", *m);
    (std::string_view(key) == "provenance" ? def.provenance : def.metrics) = **m;
  }
  LANECAST_RETURN_IF_ERROR(read_vectors(root, def));
  return def;
}

Result<std::shared_ptr<const Model>> load_model(const std::filesystem::path& path,
                                                std::uint64_t max_bytes) {
  Result<std::string> text = read_regular_file(path, max_bytes, "the model file limit");
  if (!text) return text.status();
  Result<ModelDefinition> def = model_from_text(*text);
  if (!def) return def.status().with_context(path.string());
  Result<std::shared_ptr<const Model>> model = Model::create(std::move(*def));
  if (!model) return model.status().with_context(path.string());
  return model;
}

Status save_model(const ModelDefinition& definition, const std::filesystem::path& path) {
  return write_file(path, model_to_text(definition));
}

Status attach_test_vectors(ModelDefinition& definition,
                           const std::vector<std::vector<float>>& raw_windows) {
  if (raw_windows.empty())
    return Status::invalid_argument("test vectors: expected at least one window");
  const auto window = static_cast<std::size_t>(definition.spec.features_per_window());
  std::vector<float> inputs;
  for (const auto& w : raw_windows) {
    if (w.size() != window)
      return Status::invalid_argument("test vectors: a window has the wrong size");
    inputs.insert(inputs.end(), w.begin(), w.end());
  }
  const auto k = static_cast<std::size_t>(definition.network.num_outputs());
  std::vector<float> outputs(raw_windows.size() * k);
  const LstmNetwork folded = fold_normalisation(definition.network, definition.normalisation);
  LstmWorkspace ws;
  lstm_forward(folded, definition.spec.frames, inputs.data(),
               static_cast<Eigen::Index>(raw_windows.size()), ws, outputs.data());
  definition.test_vectors.inputs = raw_windows;
  definition.test_vectors.outputs.clear();
  for (std::size_t i = 0; i < raw_windows.size(); ++i) {
    const auto begin = outputs.begin() + static_cast<std::ptrdiff_t>(i * k);
    definition.test_vectors.outputs.emplace_back(begin, begin + static_cast<std::ptrdiff_t>(k));
  }
  return Status::ok();
}

}  // namespace lanecast::core
