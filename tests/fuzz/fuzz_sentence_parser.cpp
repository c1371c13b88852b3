// libFuzzer target: the sentence parser and the maintenance server never crash on any bytes, and
// every sentence and reply they produce keeps the framing promises.
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "protocol/binary_frame.hpp"
#include "protocol/file_store.hpp"
#include "protocol/maintenance.hpp"
#include "protocol/sentence_parser.hpp"

namespace {

using namespace lps::protocol;

class Backend : public MaintenanceBackend {
 public:
  std::optional<std::size_t> get_parameter(std::string_view name, std::span<char> out) override {
    if (name != "output.rate_hz" || out.size() < value_.size()) return std::nullopt;
    std::memcpy(out.data(), value_.data(), value_.size());
    return value_.size();
  }
  Reason set_parameter(std::string_view name, std::string_view value) override {
    if (name != "output.rate_hz") return Reason::kUnknownParam;
    if (value.empty() || value.size() > 3) return Reason::kBadValue;
    value_ = std::string(value);
    return Reason::kOk;
  }
  std::size_t status(std::span<char> out) override {
    constexpr std::string_view s = "state=validated,used=7";
    std::memcpy(out.data(), s.data(), s.size());
    return s.size();
  }
  std::string_view version() override { return "lpsd fuzz"; }

 private:
  std::string value_ = "10";
};

bool well_formed_reply(std::string_view r) {
  if (r.size() < 12 || r.size() > MaintenanceServer::kReplyBytes) return false;
  if (!r.starts_with("$PLPSA,") || !r.ends_with("\r\n") || r[r.size() - 5] != '*') return false;
  std::uint8_t x = 0;
  for (std::size_t i = 1; i < r.size() - 5; ++i) {
    const char c = r[i];
    if (c < 0x20 || c > 0x7E || c == '*' || c == '$') return false;
    x ^= static_cast<std::uint8_t>(c);
  }
  constexpr char kHex[] = "0123456789ABCDEF";
  return r[r.size() - 4] == kHex[x >> 4] && r[r.size() - 3] == kHex[x & 15];
}

std::string g_scratch;

// A directory for the file store's uploads, removed when the fuzzer exits.
std::string scratch_directory() {
  char tmpl[] = "/tmp/lps_fuzz_protocol_XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) std::abort();
  g_scratch = tmpl;
  std::atexit([] {
    std::error_code ec;
    std::filesystem::remove_all(g_scratch, ec);
  });
  return g_scratch;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  SentenceParser parser;
  for (std::size_t i = 0; i < size; ++i) {
    if (parser.feed(data[i]) != ParseEvent::kSentence) continue;
    const std::string_view body = parser.body();
    if (body.size() > SentenceParser::kMaxSentenceBytes) std::abort();
    for (const char c : body)
      if (c < 0x20 || c > 0x7E || c == '*' || c == '$') std::abort();
  }
  // COBS: whatever decodes re-encodes to a block without zeros that decodes to the same bytes.
  static std::array<std::uint8_t, 4096> decoded, again;
  static std::array<std::uint8_t, cobs_max_encoded(4096)> encoded;
  if (size <= decoded.size()) {
    if (const auto n = cobs_decode({data, size}, decoded)) {
      const auto m = cobs_encode({decoded.data(), *n}, encoded);
      if (!m) std::abort();
      for (std::size_t i = 0; i < *m; ++i)
        if (encoded[i] == 0) std::abort();
      const auto k = cobs_decode({encoded.data(), *m}, again);
      if (!k || *k != *n || std::memcmp(again.data(), decoded.data(), *n) != 0) std::abort();
    }
  }
  // The whole protocol, uploads included, on a store in a scratch directory (the fuzzer's
  // inputs start with the unlock code often enough through the seed corpus).
  static const std::string dir = scratch_directory();
  FileStoreConfig store_config{dir};
  store_config.max_bytes = 4096;
  FileStore store(store_config);
  Backend backend;
  MaintenanceServer server({}, backend, store);
  std::int64_t t_ns = 0;
  for (std::size_t i = 0; i < size; ++i) {
    const std::string_view reply = server.feed(data[i], t_ns += 1000);
    if (!reply.empty() && !well_formed_reply(reply)) std::abort();
  }
  return 0;
}
