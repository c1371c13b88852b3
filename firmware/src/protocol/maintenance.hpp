// lpsd's configuration and maintenance protocol over proprietary sentences ($PLPSC in, $PLPSA out).
//
// Requests: VERSION, STATUS, GET, SET, UNLOCK, LOCK, BEGIN, CHUNK, COMMIT, ABORT, ROLLBACK; every
// request gets exactly one reply, ACK or NAK with a reason code (docs/protocol.md, "Configuration
// and maintenance protocol"; frames in tests/vectors/protocol_frames.json). Writes (SET, BEGIN,
// CHUNK, COMMIT, ROLLBACK) need UNLOCK first. An upload is BEGIN (kind, size, SHA-256), CHUNKs in
// sequence (base64 payload in a sentence, or raw in a binary COBS frame; CRC-32), COMMIT; a
// repeated BEGIN with the same file resumes after the last acknowledged chunk; the file becomes
// current only at COMMIT, atomically (FileStore). Pure apart from the FileStore it is given; the
// caller feeds bytes and writes the replies. No allocation per byte or per request: replies go to a
// fixed buffer.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "protocol/binary_frame.hpp"
#include "protocol/file_store.hpp"
#include "protocol/sentence_parser.hpp"
#include "protocol/sha256.hpp"

namespace lps::protocol {

// 2: BEGIN's ACK offers binary chunk frames (binary_frame.hpp) as a third field.
inline constexpr int kProtocolVersion = 2;
inline constexpr std::size_t kMaxChunkBytes = 128;  // 172 base64 characters: a 210-byte sentence

enum class Reason : std::uint8_t {
  kOk = 0,
  kChecksum = 1,   // the sentence's checksum is wrong
  kMalformed = 2,  // wrong field count, bad number, bad characters
  kTooLong = 3,    // the line exceeded the parser's maximum
  kUnknownCommand = 4,
  kLocked = 5,   // a write without UNLOCK (or after it expired)
  kBadCode = 6,  // UNLOCK with the wrong code
  kUnknownParam = 7,
  kBadValue = 8,     // the parameter refused the value
  kNoUpload = 9,     // CHUNK/COMMIT without BEGIN
  kBusy = 10,        // BEGIN of a different file while one is in progress (ABORT first)
  kSequence = 11,    // a chunk out of order; the reply names the expected one
  kChunkCrc = 12,    // the chunk's CRC-32 does not match its payload
  kSize = 13,        // more bytes than announced, too big, or too few at COMMIT
  kSha256 = 14,      // the whole file does not hash to the announced SHA-256
  kStore = 15,       // the file system failed (nothing changed)
  kBadKind = 16,     // not map|calibration|config|firmware
  kNoPrevious = 17,  // ROLLBACK without a previous version
};
std::string_view to_string(Reason reason);  // CHECKSUM, MALFORMED, ...

// What the daemon provides: its parameters, status and version.
class MaintenanceBackend {
 public:
  virtual ~MaintenanceBackend() = default;
  // Writes the value into out and returns its length, or nullopt for an unknown name.
  virtual std::optional<std::size_t> get_parameter(std::string_view name, std::span<char> out) = 0;
  // kOk, kUnknownParam or kBadValue. Applied only when kOk.
  virtual Reason set_parameter(std::string_view name, std::string_view value) = 0;
  // "key=value" fields separated by commas, into out; returns the length.
  virtual std::size_t status(std::span<char> out) = 0;
  virtual std::string_view version() = 0;
  // Before COMMIT makes an upload current: the complete staged file (its SHA-256 already checked)
  // is at staged_path. Return kOk to commit, or kBadValue with a printable reason in detail
  // (a beacon map with duplicate IDs, a calibration for another sensor size): nothing changes.
  virtual Reason check_upload(FileKind kind, const std::string& staged_path, std::string* detail) {
    (void)kind, (void)staged_path, (void)detail;
    return Reason::kOk;
  }
  // After a COMMIT or ROLLBACK made a new file current (the reply is already built).
  virtual void committed(FileKind kind) { (void)kind; }
};

struct MaintenanceConfig {
  std::string unlock_code = "lps";  // shared secret of UNLOCK (configurable per unit)
  std::int64_t unlock_timeout_ns = 300'000'000'000;  // writes re-lock after 5 min without one
};

// An upload in progress (the server's state between BEGIN and COMMIT/ABORT).
struct UploadState {
  FileKind kind = FileKind::kMap;
  std::uint64_t size = 0;
  Sha256Digest sha{};
  std::uint32_t next_seq = 0;  // the next chunk expected; all before it are written and ACKed
  std::uint64_t received = 0;
  Sha256 running;  // over the bytes written so far
  // Fixed by the first chunk: text (base64, kMaxChunkBytes) or binary (kMaxBinaryChunkBytes).
  // Chunk numbers count chunks of that size, so a host may not switch framing mid-upload.
  enum class Framing : std::uint8_t { kUnset, kText, kBinary } framing = Framing::kUnset;
};

class MaintenanceServer {
 public:
  static constexpr std::size_t kReplyBytes = 256;

  MaintenanceServer(MaintenanceConfig config, MaintenanceBackend& backend, FileStore& store);

  // Feeds one received byte. Returns a complete reply sentence ("$PLPSA,...*HH\r\n") to send, or
  // an empty view. Sentences other than $PLPSC (e.g. NMEA traffic) are ignored without a reply.
  // 0x00 0xA5 starts a binary chunk frame and the next 0x00 ends it; it is answered like a CHUNK.
  std::string_view feed(std::uint8_t byte, std::int64_t now_ns);

  // Handles one sentence body (between '$' and '*'), for tests and other transports.
  std::string_view handle(std::string_view body, std::int64_t now_ns);

  bool unlocked(std::int64_t now_ns) const;
  const SentenceParser& parser() const { return parser_; }
  bool upload_in_progress() const { return upload_.has_value(); }
  std::uint32_t next_chunk() const { return upload_ ? upload_->next_seq : 0; }
  // Binary frames dropped because their bytes stopped coming (kFrameGapNs).
  std::uint64_t frames_expired() const { return frames_expired_; }

 private:
  std::string_view ack(std::string_view command, std::initializer_list<std::string_view> fields);
  std::string_view nak(std::string_view command, Reason reason, std::string_view detail = {});
  std::string_view upload_begin(std::span<const std::string_view> f, std::int64_t now_ns);
  std::string_view upload_chunk(std::span<const std::string_view> f, std::int64_t now_ns);
  std::string_view binary_frame(std::int64_t now_ns);
  std::string_view accept_chunk(std::uint32_t seq, std::span<const std::uint8_t> data,
                                UploadState::Framing framing, std::int64_t now_ns);
  std::string_view upload_commit(std::int64_t now_ns);
  void drop_upload();

  MaintenanceConfig config_;
  MaintenanceBackend& backend_;
  FileStore& store_;
  SentenceParser parser_;
  std::optional<UploadState> upload_;
  std::optional<std::int64_t> unlocked_at_ns_;
  std::array<char, kReplyBytes> reply_{};
  std::array<char, 200> scratch_{};
  std::array<std::uint8_t, kMaxChunkBytes> chunk_{};
  // A binary frame being received: COBS bytes between two 0x00, decoded in place.
  bool in_frame_ = false;
  bool after_delimiter_ = false;  // the last byte was a 0x00 outside a frame
  bool frame_overflow_ = false;
  std::size_t frame_len_ = 0;
  std::int64_t frame_last_ns_ = 0;  // when its last byte came
  std::uint64_t frames_expired_ = 0;
  std::array<std::uint8_t, kMaxChunkFrameEncoded> frame_{};
};

}  // namespace lps::protocol
