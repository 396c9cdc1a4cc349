#include "service/inference/model_loader.hpp"

#include <openssl/evp.h>

#include <algorithm>
#include <vector>

#include "core/data/highd_io.hpp"
#include "core/data/number_text.hpp"

namespace lanecast::service {

namespace fs = std::filesystem;

std::string sha256_hex(std::string_view bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  return core::hex_text(digest, length);
}

namespace {

bool cancelled(const ModelRequirements& requirements) {
  return requirements.cancel != nullptr && requirements.cancel->load();
}

core::Status cancelled_status(const fs::path& path) {
  return core::Status::cancelled(path.string() + ": the load was cancelled");
}

core::Result<ServedModel> load_one(const fs::path& path, const ModelRequirements& requirements,
                                   std::int64_t now_unix_ns) {
  // A regular file within the limit, in one buffer of its size.
  core::Result<std::string> file =
      core::read_regular_file(path, requirements.max_model_bytes, "service.max_model_mib");
  if (!file) return file.status();
  const std::string& text = file.value();
  const std::string sha256 = sha256_hex(text);
  // Untrusted bytes are never parsed.
  LANECAST_RETURN_IF_ERROR(requirements.trust.check(path, text, sha256));
  if (cancelled(requirements)) return cancelled_status(path);
  core::Result<core::ModelDefinition> definition = core::model_from_text(text, requirements.cancel);
  if (!definition) return definition.status().with_context(path.string());
  if (cancelled(requirements)) return cancelled_status(path);
  core::Result<std::shared_ptr<const core::Model>> model =
      core::Model::create(std::move(definition.value()));
  if (!model) return model.status().with_context(path.string());
  const int span = model.value()->spec().span_frames();
  if (span > requirements.max_window_frames) {
    return core::Status::failed_precondition(
        path.string() + ": the model reads windows spanning " + std::to_string(span) +
        " frames, the service keeps at most " + std::to_string(requirements.max_window_frames) +
        " (session.max_window_frames)");
  }
  ServedModel served;
  served.model = std::move(model.value());
  served.path = path;
  served.loaded_unix_ns = now_unix_ns;
  served.sha256 = sha256;
  return served;
}

}  // namespace

core::Result<ServedModel> load_served_model(const fs::path& path,
                                            const ModelRequirements& requirements,
                                            std::int64_t now_unix_ns,
                                            std::vector<RejectedFile>* rejected) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return load_one(path, requirements, now_unix_ns);
  const auto reject = [&](RejectedFile file) {
    if (rejected != nullptr) rejected->push_back(std::move(file));
  };

  struct Candidate {
    fs::file_time_type modified;
    fs::path path;
  };
  std::vector<Candidate> candidates;
  for (const fs::directory_entry& entry : fs::directory_iterator(path, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name[0] == '.' || entry.path().extension() != ".json") continue;
    // An entry that cannot be read is skipped and reported, not taken for a listing failure.
    std::error_code entry_ec;
    const bool regular = entry.is_regular_file(entry_ec);  // follows symlinks
    const fs::file_time_type modified = entry.last_write_time(entry_ec);
    if (entry_ec) {
      reject({entry.path(),
              {},
              core::Status::not_found(entry.path().string() + ": cannot be read (" +
                                      entry_ec.message() + "), skipped")});
      continue;
    }
    if (regular) candidates.push_back({modified, entry.path()});
  }
  if (ec) return core::Status::io_error(path.string() + ": cannot list the model directory");
  if (candidates.empty()) {
    return core::Status::not_found(path.string() + ": no *.json model file in the directory");
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.modified != b.modified ? a.modified > b.modified : a.path < b.path;
  });
  std::string errors;
  for (const Candidate& c : candidates) {
    core::Result<ServedModel> served = load_one(c.path, requirements, now_unix_ns);
    if (served || served.status().code() == core::StatusCode::kCancelled) return served;
    reject({c.path, c.modified, served.status()});
    errors += (errors.empty() ? "" : "; ") + served.status().message();
  }
  return core::Status::failed_precondition(path.string() + ": no valid model (" + errors + ")");
}

}  // namespace lanecast::service
