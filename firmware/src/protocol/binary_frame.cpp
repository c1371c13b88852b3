// COBS-framed binary upload chunks (see binary_frame.hpp).
#include "protocol/binary_frame.hpp"

#include <array>

#include "protocol/sha256.hpp"

namespace lps::protocol {

namespace {

void put_u32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::uint32_t get_u32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

}  // namespace

std::optional<std::size_t> cobs_encode(std::span<const std::uint8_t> in,
                                       std::span<std::uint8_t> out) {
  if (out.size() < cobs_max_encoded(in.size())) return std::nullopt;
  std::size_t code_at = 0, w = 1;
  std::uint8_t code = 1;
  for (const std::uint8_t b : in) {
    if (b == 0) {
      out[code_at] = code;
      code_at = w++;
      code = 1;
      continue;
    }
    out[w++] = b;
    if (++code == 0xFF) {  // 254 data bytes: a full group without a zero
      out[code_at] = code;
      code_at = w++;
      code = 1;
    }
  }
  out[code_at] = code;
  return w;
}

std::optional<std::size_t> cobs_decode(std::span<const std::uint8_t> in,
                                       std::span<std::uint8_t> out) {
  std::size_t r = 0, w = 0;
  while (r < in.size()) {
    const std::uint8_t code = in[r++];
    if (code == 0) return std::nullopt;
    const std::size_t n = code - 1u;
    if (r + n > in.size() || w + n > out.size()) return std::nullopt;
    for (std::size_t i = 0; i < n; ++i) {
      if (in[r] == 0) return std::nullopt;
      out[w++] = in[r++];
    }
    // A group shorter than 254 ends in a zero, except the last one.
    if (code != 0xFF && r < in.size()) {
      if (w >= out.size()) return std::nullopt;
      out[w++] = 0;
    }
  }
  return w;
}

ChunkFrameError parse_chunk_frame(std::span<const std::uint8_t> block, ChunkFrame& frame) {
  if (block.size() < kChunkFrameHeader + 1 + kChunkFrameTrailer) return ChunkFrameError::kShort;
  const std::size_t body = block.size() - kChunkFrameTrailer;
  if (crc32(block.first(body)) != get_u32(block.data() + body)) return ChunkFrameError::kCrc;
  if (block[0] != kChunkFrameType) return ChunkFrameError::kType;
  frame.seq = get_u32(block.data() + 1);
  frame.payload = block.subspan(kChunkFrameHeader, body - kChunkFrameHeader);
  return ChunkFrameError::kNone;
}

std::optional<std::size_t> encode_chunk_frame(std::uint32_t seq,
                                              std::span<const std::uint8_t> payload,
                                              std::span<std::uint8_t> out) {
  if (payload.empty() || payload.size() > kMaxBinaryChunkBytes) return std::nullopt;
  if (out.size() < cobs_max_encoded(kChunkFrameHeader + payload.size() + kChunkFrameTrailer) + 3)
    return std::nullopt;
  std::array<std::uint8_t, kMaxChunkFrameDecoded> block{};
  block[0] = kChunkFrameType;
  put_u32(block.data() + 1, seq);
  for (std::size_t i = 0; i < payload.size(); ++i) block[kChunkFrameHeader + i] = payload[i];
  const std::size_t body = kChunkFrameHeader + payload.size();
  put_u32(block.data() + body, crc32(std::span<const std::uint8_t>(block.data(), body)));
  out[0] = kFrameDelimiter;
  out[1] = kFrameMarker;
  const auto n = cobs_encode(std::span<const std::uint8_t>(block.data(), body + kChunkFrameTrailer),
                             out.subspan(2));
  if (!n) return std::nullopt;
  out[2 + *n] = kFrameDelimiter;
  return *n + 3;
}

}  // namespace lps::protocol
