// COBS and binary chunk frames (protocol/binary_frame.hpp), and the maintenance server's binary
// upload replayed from tests/vectors/protocol_frames.json ("binary").
#include "protocol/binary_frame.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "protocol/file_store.hpp"
#include "protocol/maintenance.hpp"
#include "protocol_test_support.hpp"

namespace lps::protocol {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes encode(const Bytes& in) {
  Bytes out(cobs_max_encoded(in.size()));
  const auto n = cobs_encode(in, out);
  EXPECT_TRUE(n);
  out.resize(n.value_or(0));
  return out;
}

std::optional<Bytes> decode(const Bytes& in) {
  Bytes out(in.size());
  const auto n = cobs_decode(in, out);
  if (!n) return std::nullopt;
  out.resize(*n);
  return out;
}

// The examples of Cheshire & Baker's paper (as tabulated on Wikipedia's COBS page).
TEST(Cobs, KnownEncodings) {
  EXPECT_EQ(encode({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x11, 0x00}), (Bytes{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(encode({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(encode({0x11, 0x22, 0x33, 0x44}), (Bytes{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(encode({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  Bytes run(254);
  for (std::size_t i = 0; i < run.size(); ++i) run[i] = static_cast<std::uint8_t>(i + 1);
  Bytes want{0xFF};
  want.insert(want.end(), run.begin(), run.end());
  want.push_back(0x01);
  EXPECT_EQ(encode(run), want);
}

TEST(Cobs, RoundTripsAnyBytesAndNeverEmitsZero) {
  std::mt19937 rng(11);
  for (std::size_t len : {0u, 1u, 253u, 254u, 255u, 508u, 509u, 1033u}) {
    for (int trial = 0; trial < 20; ++trial) {
      Bytes in(len);
      const int zeros = trial % 4;  // none, few, many, all
      for (auto& b : in) {
        const auto r = rng();
        b = static_cast<std::uint8_t>(zeros == 3 ? 0
                                      : (zeros > 0 && r % (zeros == 1 ? 97 : 3) == 0)
                                          ? 0
                                          : (r % 255 + 1));
      }
      const Bytes enc = encode(in);
      EXPECT_LE(enc.size(), cobs_max_encoded(len));
      for (auto b : enc) ASSERT_NE(b, 0) << "len " << len;
      ASSERT_EQ(decode(enc), in) << "len " << len << " trial " << trial;
    }
  }
}

TEST(Cobs, RefusesInvalidBlocks) {
  EXPECT_FALSE(decode({0x05, 0x11, 0x22}));        // the group runs past the end
  EXPECT_FALSE(decode({0x03, 0x11, 0x00, 0x22}));  // a zero inside a block
  EXPECT_FALSE(decode({0x00}));
  Bytes out(2);
  const Bytes in{0x05, 0x11, 0x22, 0x33, 0x44};
  EXPECT_FALSE(cobs_decode(in, out)) << "does not fit";
  Bytes small(3);
  EXPECT_FALSE(cobs_encode(Bytes(5, 1), small));
}

TEST(ChunkFrame, EncodesParsesAndRejectsDamage) {
  Bytes payload(kMaxBinaryChunkBytes);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  std::array<std::uint8_t, kMaxChunkFrameEncoded + 3> wire{};
  const auto n = encode_chunk_frame(77, payload, wire);
  ASSERT_TRUE(n);
  EXPECT_LE(*n, kMaxChunkFrameEncoded + 3);
  EXPECT_EQ(wire[0], kFrameDelimiter);
  EXPECT_EQ(wire[1], kFrameMarker);
  EXPECT_EQ(wire[*n - 1], kFrameDelimiter);
  // The overhead the protocol promises: under 1.7 % for a full chunk (1041 bytes).
  EXPECT_EQ(*n, 1041u);
  EXPECT_LT(static_cast<double>(*n) / static_cast<double>(payload.size()), 1.017);
  Bytes block(wire.begin() + 2, wire.begin() + static_cast<long>(*n) - 1);
  const auto len = cobs_decode(block, block);  // in place
  ASSERT_TRUE(len);
  ChunkFrame f;
  ASSERT_EQ(parse_chunk_frame(std::span(block.data(), *len), f), ChunkFrameError::kNone);
  EXPECT_EQ(f.seq, 77u);
  EXPECT_EQ(Bytes(f.payload.begin(), f.payload.end()), payload);
  for (std::size_t i = 0; i < *len; i += 97) {  // any flipped bit is caught
    Bytes bad(block.begin(), block.begin() + static_cast<long>(*len));
    bad[i] ^= 0x04;
    EXPECT_EQ(parse_chunk_frame(bad, f), ChunkFrameError::kCrc) << i;
  }
  EXPECT_EQ(parse_chunk_frame(std::span(block.data(), 8), f), ChunkFrameError::kShort);
  EXPECT_FALSE(encode_chunk_frame(0, {}, wire));
  Bytes big(kMaxBinaryChunkBytes + 1, 1);
  EXPECT_FALSE(encode_chunk_frame(0, big, wire));
}

nlohmann::json vectors() {
  std::ifstream in(std::string(LPS_SOURCE_DIR) + "/tests/vectors/protocol_frames.json");
  EXPECT_TRUE(in.good());
  return nlohmann::json::parse(in);
}

class Backend : public MaintenanceBackend {
 public:
  explicit Backend(std::string version) : version_(std::move(version)) {}
  std::optional<std::size_t> get_parameter(std::string_view, std::span<char>) override {
    return std::nullopt;
  }
  Reason set_parameter(std::string_view, std::string_view) override {
    return Reason::kUnknownParam;
  }
  std::size_t status(std::span<char>) override { return 0; }
  std::string_view version() override { return version_; }

 private:
  std::string version_;
};

std::string from_hex(const std::string& hex) {
  std::string bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2)
    bytes += static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16));
  return bytes;
}

TEST(ChunkFrame, VectorBinaryUpload) {
  const auto v = vectors();
  const auto& bin = v.at("binary");
  test::ScratchDir dir;
  FileStore store({dir.path()});
  Backend backend(v.at("backend").at("version").get<std::string>());
  MaintenanceConfig config;
  config.unlock_code = v.at("unlock_code").get<std::string>();
  MaintenanceServer server(config, backend, store);
  for (const auto& step : bin.at("exchanges")) {
    const std::string name = step.at("name").get<std::string>();
    std::vector<std::string> replies;
    for (const char c : from_hex(step.at("send_hex").get<std::string>())) {
      const auto r = server.feed(static_cast<std::uint8_t>(c), 0);
      if (!r.empty()) replies.emplace_back(r);
    }
    EXPECT_EQ(replies, step.at("expect").get<std::vector<std::string>>()) << name;
  }
  std::vector<std::uint8_t> want(bin.at("size").get<std::size_t>() + 4);
  const auto n = base64_decode(bin.at("content_base64").get<std::string>(), want);
  ASSERT_TRUE(n);
  want.resize(*n);
  const std::string got = test::read_file(store.current_path(FileKind::kCalibration));
  EXPECT_EQ(Bytes(got.begin(), got.end()), want);
}

// A frame whose closing 0x00 is lost would swallow the requests after it; once its bytes have
// stopped for kFrameGapNs it is dropped, and the next request is read as text.
TEST(ChunkFrame, AFrameCutShortExpiresAfterTheGap) {
  test::ScratchDir dir;
  FileStore store({dir.path()});
  Backend backend("lpsd test");
  MaintenanceServer server({}, backend, store);
  auto feed = [&server](const std::string& bytes, std::int64_t t_ns) {
    std::vector<std::string> replies;
    for (const char c : bytes) {
      const auto r = server.feed(static_cast<std::uint8_t>(c), t_ns);
      if (!r.empty()) replies.emplace_back(r);
    }
    return replies;
  };
  std::array<std::uint8_t, kMaxChunkFrameEncoded + 3> wire{};
  const Bytes payload(kMaxBinaryChunkBytes, 0x5A);
  const auto n = encode_chunk_frame(0, payload, wire);
  ASSERT_TRUE(n);
  const std::string cut(reinterpret_cast<const char*>(wire.data()), *n / 2);
  const std::string version = "$PLPSC,VERSION*2A\r\n";
  EXPECT_TRUE(feed(cut, 0).empty());
  EXPECT_TRUE(feed(version, 50'000'000).empty()) << "within the gap: still part of the frame";
  EXPECT_EQ(server.frames_expired(), 0u);
  const auto replies = feed(version, 50'000'000 + kFrameGapNs + 1);
  ASSERT_EQ(replies.size(), 1u);
  EXPECT_TRUE(replies[0].starts_with("$PLPSA,VERSION,ACK,lpsd test,2*")) << replies[0];
  EXPECT_EQ(server.frames_expired(), 1u);
}

}  // namespace
}  // namespace lps::protocol
