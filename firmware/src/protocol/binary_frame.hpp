// Binary upload chunks on the maintenance link: COBS-framed, CRC-32 checked (docs/protocol.md,
// "Binary chunks").
//
// A chunk in a $PLPSC,CHUNK sentence travels as base64 (4 characters per 3 bytes) in a sentence
// capped at 256 bytes: 1.6 wire bytes per file byte. A binary chunk frame carries up to
// kMaxBinaryChunkBytes raw bytes for 1.7 % overhead:
//
//   0x00 0xA5  COBS( 'C'  seq (u32 little-endian)  payload (1..1024 bytes)  crc32 (u32 LE) )  0x00
//
// The CRC-32 (zlib's) covers the type byte, the sequence number and the payload. COBS
// (Consistent Overhead Byte Stuffing, Cheshire & Baker 1999) removes every 0x00 from the block,
// so 0x00 only ever delimits frames, and no NMEA sentence contains one: a receiver tells the two
// apart by that byte, and a frame cut short or damaged costs that frame, never the next. The
// marker 0xA5 after the opening 0x00 (no sentence byte, and not what a line break condition
// reads as) keeps a stray 0x00 of line noise from opening a frame that would swallow requests.
// Pure functions over caller-owned buffers; nothing allocates.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

namespace lps::protocol {

inline constexpr std::uint8_t kFrameDelimiter = 0x00;
inline constexpr std::uint8_t kFrameMarker = 0xA5;
inline constexpr std::uint8_t kChunkFrameType = 'C';
inline constexpr std::size_t kMaxBinaryChunkBytes = 1024;
inline constexpr std::size_t kChunkFrameHeader = 1 + 4;  // type, sequence number
inline constexpr std::size_t kChunkFrameTrailer = 4;     // CRC-32
inline constexpr std::size_t kMaxChunkFrameDecoded =
    kChunkFrameHeader + kMaxBinaryChunkBytes + kChunkFrameTrailer;
// COBS adds one code byte per 254 data bytes, and one at the start.
inline constexpr std::size_t cobs_max_encoded(std::size_t n) { return n + n / 254 + 1; }
inline constexpr std::size_t kMaxChunkFrameEncoded = cobs_max_encoded(kMaxChunkFrameDecoded);
// A frame's bytes arrive back to back (a 1 kB frame takes 1.1 s even at 9600 baud, a byte every
// ms): a frame still open after this long without a byte was cut short, and is dropped, so a
// text request after a lost closing 0x00 is read as text once the host has waited its reply
// timeout (2 s by default; docs/protocol.md). It is measured between reads of the port, so it
// also has to outlast a stall of the reading loop on a loaded machine.
inline constexpr std::int64_t kFrameGapNs = 500'000'000;

// COBS-encodes `in` into `out` (no delimiters added); returns the encoded length, or nullopt when
// `out` is smaller than cobs_max_encoded(in.size()).
std::optional<std::size_t> cobs_encode(std::span<const std::uint8_t> in,
                                       std::span<std::uint8_t> out);

// Decodes a COBS block (without its delimiters) into `out`; nullopt when the block is not valid
// COBS (a 0x00 inside it, a code byte pointing past its end) or does not fit. `out` may be `in`
// itself: decoding never writes ahead of where it reads.
std::optional<std::size_t> cobs_decode(std::span<const std::uint8_t> in,
                                       std::span<std::uint8_t> out);

enum class ChunkFrameError : std::uint8_t { kNone, kShort, kType, kCrc };

struct ChunkFrame {
  std::uint32_t seq = 0;
  std::span<const std::uint8_t> payload;  // into the decoded block
};

// Checks a decoded block: length, type byte, CRC. On success `frame` views into `block`.
ChunkFrameError parse_chunk_frame(std::span<const std::uint8_t> block, ChunkFrame& frame);

// Writes the whole frame, delimiters and marker included, into `out` (at least
// kMaxChunkFrameEncoded + 3 bytes); returns its length, or nullopt for an empty or oversize
// payload. The host side of the format, for tests, the fuzz target and tools.
std::optional<std::size_t> encode_chunk_frame(std::uint32_t seq,
                                              std::span<const std::uint8_t> payload,
                                              std::span<std::uint8_t> out);

}  // namespace lps::protocol
