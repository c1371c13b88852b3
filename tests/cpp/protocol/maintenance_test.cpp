// lps::protocol::MaintenanceServer replayed from tests/vectors/protocol_frames.json, plus uploads
// interrupted at random points and failing stores.
#include "protocol/maintenance.hpp"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "protocol_test_support.hpp"

namespace lps::protocol {
namespace {

nlohmann::json vectors() {
  std::ifstream in(std::string(LPS_SOURCE_DIR) + "/tests/vectors/protocol_frames.json");
  EXPECT_TRUE(in.good());
  return nlohmann::json::parse(in);
}

// The backend the vectors describe: named parameters, each with its accepted values.
class FakeBackend : public MaintenanceBackend {
 public:
  explicit FakeBackend(const nlohmann::json& b)
      : version_(b.at("version").get<std::string>()), status_(b.at("status").get<std::string>()) {
    for (const auto& [name, p] : b.at("parameters").items()) {
      values_[name] = p.at("value").get<std::string>();
      accept_[name] = p.at("accept").get<std::vector<std::string>>();
    }
  }
  std::optional<std::size_t> get_parameter(std::string_view name, std::span<char> out) override {
    const auto it = values_.find(std::string(name));
    if (it == values_.end() || it->second.size() > out.size()) return std::nullopt;
    std::memcpy(out.data(), it->second.data(), it->second.size());
    return it->second.size();
  }
  Reason set_parameter(std::string_view name, std::string_view value) override {
    const auto it = accept_.find(std::string(name));
    if (it == accept_.end()) return Reason::kUnknownParam;
    for (const auto& a : it->second)
      if (a == value) {
        values_[std::string(name)] = std::string(value);
        return Reason::kOk;
      }
    return Reason::kBadValue;
  }
  std::size_t status(std::span<char> out) override {
    const std::size_t n = std::min(status_.size(), out.size());
    std::memcpy(out.data(), status_.data(), n);
    return n;
  }
  std::string_view version() override { return version_; }

 private:
  std::string version_, status_;
  std::map<std::string, std::string> values_;
  std::map<std::string, std::vector<std::string>> accept_;
};

// Feeds bytes; collects every reply.
std::vector<std::string> send(MaintenanceServer& s, const std::string& bytes, std::int64_t t_ns) {
  std::vector<std::string> replies;
  for (const char c : bytes) {
    const auto r = s.feed(static_cast<std::uint8_t>(c), t_ns);
    if (!r.empty()) replies.emplace_back(r);
  }
  return replies;
}

MaintenanceConfig config_from(const nlohmann::json& v) {
  MaintenanceConfig c;
  c.unlock_code = v.at("unlock_code").get<std::string>();
  c.unlock_timeout_ns = v.at("unlock_timeout_s").get<std::int64_t>() * 1'000'000'000;
  return c;
}

std::string decode_base64(const std::string& text) {
  std::vector<std::uint8_t> out(text.size());
  const auto n = base64_decode(text, out);
  EXPECT_TRUE(n);
  return std::string(reinterpret_cast<const char*>(out.data()), n.value_or(0));
}

TEST(Maintenance, VectorSession) {
  const auto v = vectors();
  test::ScratchDir dir;
  FileStore store({dir.path()});
  test::write_file(store.current_path(FileKind::kMap), "the old map\n");
  FakeBackend backend(v.at("backend"));
  MaintenanceServer server(config_from(v), backend, store);
  for (const auto& step : v.at("exchanges")) {
    const std::string name = step.at("name").get<std::string>();
    const auto t_ns = static_cast<std::int64_t>(step.at("t_s").get<double>() * 1e9);
    const auto replies = send(server, step.at("send").get<std::string>(), t_ns);
    ASSERT_EQ(replies.size(), 1u) << name;
    EXPECT_EQ(replies[0], step.at("expect").get<std::string>()) << name;
  }
  // The committed map is exactly the file; the old one is kept for rollback.
  const auto& file = v.at("file");
  EXPECT_EQ(test::read_file(store.current_path(FileKind::kMap)),
            decode_base64(file.at("content_base64").get<std::string>()));
  EXPECT_EQ(test::read_file(store.previous_path(FileKind::kMap)), "the old map\n");
  EXPECT_FALSE(test::exists(store.staging_path(FileKind::kCalibration)));
}

TEST(Maintenance, VectorBadInput) {
  const auto v = vectors();
  test::ScratchDir dir;
  FileStore store({dir.path()});
  FakeBackend backend(v.at("backend"));
  for (const auto& c : v.at("bad_input")) {
    const std::string name = c.at("name").get<std::string>();
    MaintenanceServer server(config_from(v), backend, store);
    std::string bytes;
    if (c.contains("send_hex")) {
      const std::string hex = c.at("send_hex").get<std::string>();
      for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
        bytes += static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16));
    } else {
      bytes = c.at("send").get<std::string>();
    }
    EXPECT_EQ(send(server, bytes, 0), c.at("expect").get<std::vector<std::string>>()) << name;
  }
}

// The host side of an upload, as tests/vectors/make_protocol_frames.py writes it.
std::string request(const std::string& body) {
  unsigned x = 0;
  const std::string b = "PLPSC," + body;
  for (const char c : b) x ^= static_cast<unsigned char>(c);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", x);
  return "$" + b + "*" + hex + "\r\n";
}

std::vector<std::string> chunk_requests(const std::string& content) {
  std::vector<std::string> out;
  for (std::size_t i = 0, seq = 0; i < content.size(); i += kMaxChunkBytes, ++seq) {
    const std::string part = content.substr(i, kMaxChunkBytes);
    const auto* p = reinterpret_cast<const std::uint8_t*>(part.data());
    std::array<char, 200> b64{};
    const std::size_t n = base64_encode({p, part.size()}, b64);
    char crc[9];
    std::snprintf(crc, sizeof crc, "%08X", crc32({p, part.size()}));
    out.push_back(
        request("CHUNK," + std::to_string(seq) + "," + std::string(b64.data(), n) + "," + crc));
  }
  return out;
}

std::string sha_hex(const std::string& content) {
  std::array<char, 64> h{};
  to_hex(sha256(content), h);
  return std::string(h.data(), 64);
}

TEST(Maintenance, UploadInterruptedAtRandomPointsChangesNothing) {
  const auto v = vectors();
  FakeBackend backend(v.at("backend"));
  const unsigned seed = std::random_device{}();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::string content;
  for (int i = 0; i < 2000; ++i) content += static_cast<char>(rng() % 256);
  const auto chunks = chunk_requests(content);
  std::string session =
      request("UNLOCK,lps") +
      request("BEGIN,config," + std::to_string(content.size()) + "," + sha_hex(content));
  for (const auto& c : chunks) session += c;
  // Cut anywhere before the COMMIT: bytes lost, link dropped, daemon restarted.
  for (int trial = 0; trial < 40; ++trial) {
    test::ScratchDir dir;
    const std::size_t cut = rng() % (session.size() + 1);
    std::string current;
    {
      FileStore store({dir.path()});
      current = store.current_path(FileKind::kConfig);
      test::write_file(current, "old: config\n");
      MaintenanceServer server({}, backend, store);
      send(server, session.substr(0, cut), 0);
      EXPECT_EQ(test::read_file(current), "old: config\n") << "cut at " << cut;
    }
    FileStore store({dir.path()});
    EXPECT_EQ(test::read_file(current), "old: config\n") << "cut at " << cut;
    EXPECT_FALSE(test::exists(store.staging_path(FileKind::kConfig)));
  }
  // Resume on the same link: the host re-sends BEGIN and continues after the last ACK.
  test::ScratchDir dir;
  FileStore store({dir.path()});
  MaintenanceServer server({}, backend, store);
  const std::string begin =
      request("BEGIN,config," + std::to_string(content.size()) + "," + sha_hex(content));
  send(server, request("UNLOCK,lps") + begin, 0);
  for (std::size_t i = 0; i < chunks.size() / 2; ++i) send(server, chunks[i], 0);
  const auto resumed = send(server, begin, 0);
  ASSERT_EQ(resumed.size(), 1u);
  EXPECT_NE(resumed[0].find(",ACK," + std::to_string(chunks.size() / 2) + ",128,1024*"),
            std::string::npos)
      << resumed[0];
  for (std::size_t i = chunks.size() / 2; i < chunks.size(); ++i) send(server, chunks[i], 0);
  const auto done = send(server, request("COMMIT"), 0);
  ASSERT_EQ(done.size(), 1u);
  EXPECT_NE(done[0].find("ACK,config,2000"), std::string::npos) << done[0];
  EXPECT_EQ(test::read_file(store.current_path(FileKind::kConfig)), content);
}

TEST(Maintenance, StoreFailureAtCommitIsANakAndChangesNothing) {
  const auto v = vectors();
  FakeBackend backend(v.at("backend"));
  test::ScratchDir dir;
  FileStore store({dir.path()});
  test::write_file(store.current_path(FileKind::kMap), "old\n");
  store.fail_before = [](StoreStep s) { return s == StoreStep::kRename; };
  MaintenanceServer server({}, backend, store);
  const std::string content = "new map\n";
  std::string s = request("UNLOCK,lps") +
                  request("BEGIN,map," + std::to_string(content.size()) + "," + sha_hex(content));
  for (const auto& c : chunk_requests(content)) s += c;
  send(server, s, 0);
  const auto r = send(server, request("COMMIT"), 0);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_NE(r[0].find("NAK,15,STORE,io"), std::string::npos) << r[0];
  EXPECT_EQ(test::read_file(store.current_path(FileKind::kMap)), "old\n");
  EXPECT_FALSE(server.upload_in_progress());
  EXPECT_FALSE(test::exists(store.staging_path(FileKind::kMap)));
}

TEST(Maintenance, NoUnlockCodeMeansNoWrites) {
  const auto v = vectors();
  FakeBackend backend(v.at("backend"));
  test::ScratchDir dir;
  FileStore store({dir.path()});
  MaintenanceConfig c;
  c.unlock_code = "";
  MaintenanceServer server(c, backend, store);
  const auto r = send(server, request("UNLOCK,") + request("SET,output.talker,GP"), 0);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NE(r[0].find("NAK,6,BAD_CODE"), std::string::npos);
  EXPECT_NE(r[1].find("NAK,5,LOCKED"), std::string::npos);
}

}  // namespace
}  // namespace lps::protocol
