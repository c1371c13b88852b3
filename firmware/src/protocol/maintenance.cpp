// lpsd's configuration and maintenance protocol (see maintenance.hpp and docs/protocol.md).
#include "protocol/maintenance.hpp"

#include <charconv>
#include <utility>

#include "nmea/sentence_writer.hpp"

namespace lps::protocol {

namespace {

constexpr std::size_t kMaxFields = 8;

// Splits "A,B,C" into at most kMaxFields views; returns the count, or kMaxFields + 1 if more.
std::size_t split(std::string_view body, std::array<std::string_view, kMaxFields>& out) {
  std::size_t n = 0, pos = 0;
  while (true) {
    if (n == kMaxFields) return kMaxFields + 1;
    const std::size_t comma = body.find(',', pos);
    out[n++] = body.substr(pos, comma == std::string_view::npos ? comma : comma - pos);
    if (comma == std::string_view::npos) return n;
    pos = comma + 1;
  }
}

template <typename T>
std::optional<T> parse_unsigned(std::string_view s) {
  if (s.empty() || s.size() > 20) return std::nullopt;
  for (const char c : s)
    if (c < '0' || c > '9') return std::nullopt;
  T v{};
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<std::uint32_t> parse_hex32(std::string_view s) {
  if (s.size() != 8) return std::nullopt;
  std::uint32_t v = 0;
  for (const char c : s) {
    int d = -1;
    if (c >= '0' && c <= '9')
      d = c - '0';
    else if (c >= 'A' && c <= 'F')
      d = c - 'A' + 10;
    else if (c >= 'a' && c <= 'f')
      d = c - 'a' + 10;
    if (d < 0) return std::nullopt;
    v = (v << 4) | static_cast<std::uint32_t>(d);
  }
  return v;
}

// A value that can travel in a field: printable, no field or sentence delimiters.
bool field_safe(std::string_view s) {
  for (const char c : s)
    if (c < 0x20 || c > 0x7E || c == ',' || c == '*' || c == '$' || c == '!' || c == '\\' ||
        c == '^' || c == '~')
      return false;
  return true;
}

}  // namespace

std::string_view to_string(Reason reason) {
  switch (reason) {
    case Reason::kOk:
      return "OK";
    case Reason::kChecksum:
      return "CHECKSUM";
    case Reason::kMalformed:
      return "MALFORMED";
    case Reason::kTooLong:
      return "TOO_LONG";
    case Reason::kUnknownCommand:
      return "UNKNOWN_COMMAND";
    case Reason::kLocked:
      return "LOCKED";
    case Reason::kBadCode:
      return "BAD_CODE";
    case Reason::kUnknownParam:
      return "UNKNOWN_PARAM";
    case Reason::kBadValue:
      return "BAD_VALUE";
    case Reason::kNoUpload:
      return "NO_UPLOAD";
    case Reason::kBusy:
      return "BUSY";
    case Reason::kSequence:
      return "SEQUENCE";
    case Reason::kChunkCrc:
      return "CHUNK_CRC";
    case Reason::kSize:
      return "SIZE";
    case Reason::kSha256:
      return "SHA256";
    case Reason::kStore:
      return "STORE";
    case Reason::kBadKind:
      return "BAD_KIND";
    case Reason::kNoPrevious:
      return "NO_PREVIOUS";
  }
  return "UNKNOWN";
}

MaintenanceServer::MaintenanceServer(MaintenanceConfig config, MaintenanceBackend& backend,
                                     FileStore& store)
    : config_(std::move(config)), backend_(backend), store_(store) {}

bool MaintenanceServer::unlocked(std::int64_t now_ns) const {
  return unlocked_at_ns_ && now_ns >= *unlocked_at_ns_ &&
         now_ns - *unlocked_at_ns_ < config_.unlock_timeout_ns;
}

std::string_view MaintenanceServer::ack(std::string_view command,
                                        std::initializer_list<std::string_view> fields) {
  nmea::SentenceWriter w(reply_);
  w.begin("PLPSA");
  w.field(command);
  w.field("ACK");
  for (const auto f : fields) w.field(f);
  if (w.end() == 0) return nak(command, Reason::kTooLong);
  return w.view();
}

std::string_view MaintenanceServer::nak(std::string_view command, Reason reason,
                                        std::string_view detail) {
  nmea::SentenceWriter w(reply_);
  w.begin("PLPSA");
  w.field(field_safe(command) && command.size() <= 16 ? command : "ERR");
  w.field("NAK");
  w.field_int(static_cast<int>(reason));
  w.field(to_string(reason));
  if (!detail.empty()) w.field(detail);
  w.end();
  return w.view();
}

void MaintenanceServer::drop_upload() {
  store_.abort();
  upload_.reset();
}

std::string_view MaintenanceServer::feed(std::uint8_t byte, std::int64_t now_ns) {
  if (in_frame_ && now_ns - frame_last_ns_ > kFrameGapNs) {
    in_frame_ = false;  // cut short (its closing 0x00 was lost): this byte starts afresh
    ++frames_expired_;
  }
  if (in_frame_) {
    frame_last_ns_ = now_ns;
    if (byte != kFrameDelimiter) {
      if (frame_len_ < frame_.size()) {
        frame_[frame_len_++] = byte;
        return {};
      }
      // Longer than any frame: its closing 0x00 was lost and what follows is being swallowed.
      // Back to sentences at once, so at most one frame's worth of requests is lost.
      in_frame_ = false;
      frame_overflow_ = true;
      return binary_frame(now_ns);
    }
    in_frame_ = false;
    after_delimiter_ = true;  // this 0x00 may also open the next frame
    return binary_frame(now_ns);
  }
  if (after_delimiter_) {
    after_delimiter_ = false;
    if (byte == kFrameMarker) {  // 0x00 0xA5: a binary frame starts
      in_frame_ = true;
      frame_overflow_ = false;
      frame_len_ = 0;
      frame_last_ns_ = now_ns;
      return {};
    }
    // A stray 0x00 (a line break condition reads as one): the byte after it is text again.
  }
  if (byte == kFrameDelimiter) {  // never inside a sentence
    parser_.reset();
    after_delimiter_ = true;
    return {};
  }
  const ParseEvent e = parser_.feed(byte);
  if (e == ParseEvent::kNone) return {};
  if (e == ParseEvent::kSentence) return handle(parser_.body(), now_ns);
  // A broken line gets a NAK only when it was meant for us; other traffic stays silent.
  if (!parser_.partial().starts_with("PLPSC")) return {};
  switch (e) {
    case ParseEvent::kBadChecksum:
      return nak("ERR", Reason::kChecksum);
    case ParseEvent::kOversize:
      return nak("ERR", Reason::kTooLong);
    default:
      return nak("ERR", Reason::kMalformed);
  }
}

std::string_view MaintenanceServer::handle(std::string_view body, std::int64_t now_ns) {
  std::array<std::string_view, kMaxFields> f;
  const std::size_t n = split(body, f);
  if (f[0] != "PLPSC") return {};
  if (n < 2 || n > kMaxFields) return nak("ERR", Reason::kMalformed);
  const std::string_view cmd = f[1];
  const std::span<const std::string_view> args(f.data() + 2, n - 2);
  const bool is_write =
      cmd == "SET" || cmd == "BEGIN" || cmd == "CHUNK" || cmd == "COMMIT" || cmd == "ROLLBACK";
  if (is_write && !unlocked(now_ns)) return nak(cmd, Reason::kLocked);

  if (cmd == "VERSION") {
    if (!args.empty()) return nak(cmd, Reason::kMalformed);
    char proto[8];
    const auto r = std::to_chars(proto, proto + sizeof proto, kProtocolVersion);
    const std::string_view v = backend_.version();
    return ack(cmd, {field_safe(v) ? v : std::string_view("?"),
                     std::string_view(proto, static_cast<std::size_t>(r.ptr - proto))});
  }
  if (cmd == "STATUS") {
    if (!args.empty()) return nak(cmd, Reason::kMalformed);
    const std::size_t len = backend_.status(scratch_);
    return ack(cmd, {std::string_view(scratch_.data(), std::min(len, scratch_.size()))});
  }
  if (cmd == "UNLOCK") {
    if (args.size() != 1) return nak(cmd, Reason::kMalformed);
    if (config_.unlock_code.empty() || args[0] != config_.unlock_code) {
      unlocked_at_ns_.reset();
      return nak(cmd, Reason::kBadCode);
    }
    unlocked_at_ns_ = now_ns;
    char t[24];
    const auto r = std::to_chars(t, t + sizeof t, config_.unlock_timeout_ns / 1'000'000'000);
    return ack(cmd, {std::string_view(t, static_cast<std::size_t>(r.ptr - t))});
  }
  if (cmd == "LOCK") {
    if (!args.empty()) return nak(cmd, Reason::kMalformed);
    unlocked_at_ns_.reset();
    return ack(cmd, {});
  }
  if (cmd == "GET") {
    if (args.size() != 1 || args[0].empty()) return nak(cmd, Reason::kMalformed);
    const auto len = backend_.get_parameter(args[0], scratch_);
    if (!len) return nak(cmd, Reason::kUnknownParam, field_safe(args[0]) ? args[0] : "");
    const std::string_view value(scratch_.data(), std::min(*len, scratch_.size()));
    if (!field_safe(value)) return nak(cmd, Reason::kBadValue);
    return ack(cmd, {args[0], value});
  }
  if (cmd == "SET") {
    if (args.size() != 2 || args[0].empty()) return nak(cmd, Reason::kMalformed);
    const Reason r = backend_.set_parameter(args[0], args[1]);
    if (r != Reason::kOk) return nak(cmd, r, args[0]);
    unlocked_at_ns_ = now_ns;
    return ack(cmd, {args[0], args[1]});
  }
  if (cmd == "BEGIN") return upload_begin(args, now_ns);
  if (cmd == "CHUNK") return upload_chunk(args, now_ns);
  if (cmd == "COMMIT") {
    if (!args.empty()) return nak(cmd, Reason::kMalformed);
    return upload_commit(now_ns);
  }
  if (cmd == "ABORT") {
    if (!args.empty()) return nak(cmd, Reason::kMalformed);
    const bool had = upload_.has_value();
    drop_upload();
    return ack(cmd, {had ? "ABORTED" : "IDLE"});
  }
  if (cmd == "ROLLBACK") {
    if (args.size() != 1) return nak(cmd, Reason::kMalformed);
    const auto kind = parse_file_kind(args[0]);
    if (!kind) return nak(cmd, Reason::kBadKind);
    if (upload_ && upload_->kind == *kind) return nak(cmd, Reason::kBusy);
    const StoreError e = store_.rollback(*kind);
    if (e == StoreError::kNoPrevious) return nak(cmd, Reason::kNoPrevious, args[0]);
    if (e != StoreError::kNone) return nak(cmd, Reason::kStore, to_string(e));
    unlocked_at_ns_ = now_ns;
    const std::string_view reply = ack(cmd, {args[0]});
    backend_.committed(*kind);
    return reply;
  }
  return nak(field_safe(cmd) ? cmd : "ERR", Reason::kUnknownCommand);
}

std::string_view MaintenanceServer::upload_begin(std::span<const std::string_view> f,
                                                 std::int64_t now_ns) {
  constexpr std::string_view cmd = "BEGIN";
  if (f.size() != 3) return nak(cmd, Reason::kMalformed);
  const auto kind = parse_file_kind(f[0]);
  if (!kind) return nak(cmd, Reason::kBadKind);
  const auto size = parse_unsigned<std::uint64_t>(f[1]);
  if (!size) return nak(cmd, Reason::kMalformed);
  const auto sha = parse_sha256_hex(f[2]);
  if (!sha) return nak(cmd, Reason::kMalformed);
  if (*size == 0 || *size > store_.config().max_bytes) return nak(cmd, Reason::kSize);
  char next[16], max_chunk[8], max_binary[8];
  auto fmt = [](char* b, std::size_t cap, std::uint64_t v) {
    const auto r = std::to_chars(b, b + cap, v);
    return std::string_view(b, static_cast<std::size_t>(r.ptr - b));
  };
  const std::string_view max_chunk_text = fmt(max_chunk, sizeof max_chunk, kMaxChunkBytes);
  const std::string_view max_binary_text = fmt(max_binary, sizeof max_binary, kMaxBinaryChunkBytes);
  if (upload_) {
    if (upload_->kind == *kind && upload_->size == *size && upload_->sha == *sha) {
      unlocked_at_ns_ = now_ns;  // resume: the same file, continue after the last ACKed chunk
      return ack(cmd, {fmt(next, sizeof next, upload_->next_seq), max_chunk_text, max_binary_text});
    }
    return nak(cmd, Reason::kBusy, to_string(upload_->kind));
  }
  const StoreError e = store_.begin(*kind, *size);
  if (e == StoreError::kSize) return nak(cmd, Reason::kSize);
  if (e != StoreError::kNone) {
    store_.abort();
    return nak(cmd, Reason::kStore, to_string(e));
  }
  upload_.emplace();
  upload_->kind = *kind;
  upload_->size = *size;
  upload_->sha = *sha;
  unlocked_at_ns_ = now_ns;
  return ack(cmd, {"0", max_chunk_text, max_binary_text});
}

std::string_view MaintenanceServer::upload_chunk(std::span<const std::string_view> f,
                                                 std::int64_t now_ns) {
  constexpr std::string_view cmd = "CHUNK";
  if (!upload_) return nak(cmd, Reason::kNoUpload);
  if (f.size() != 3) return nak(cmd, Reason::kMalformed);
  const auto seq = parse_unsigned<std::uint32_t>(f[0]);
  const auto crc = parse_hex32(f[2]);
  if (!seq || !crc || f[1].empty()) return nak(cmd, Reason::kMalformed);
  // Order and duplicates first (a re-sent old chunk is acknowledged without decoding it), then
  // the payload; accept_chunk() checks framing, size and writes.
  if (*seq != upload_->next_seq) return accept_chunk(*seq, {}, UploadState::Framing::kText, now_ns);
  const auto len = base64_decode(f[1], chunk_);
  if (!len || *len == 0) return nak(cmd, Reason::kMalformed);
  const std::span<const std::uint8_t> data(chunk_.data(), *len);
  if (crc32(data) != *crc) {
    char num[16];
    const auto r = std::to_chars(num, num + sizeof num, upload_->next_seq);
    return nak(cmd, Reason::kChunkCrc,
               std::string_view(num, static_cast<std::size_t>(r.ptr - num)));
  }
  return accept_chunk(*seq, data, UploadState::Framing::kText, now_ns);
}

std::string_view MaintenanceServer::binary_frame(std::int64_t now_ns) {
  // A damaged frame names no trustworthy chunk number: during an upload it is refused like a
  // damaged sentence (command ERR) so the host sends it again at once; otherwise it is line
  // noise with zero bytes in it, and stays unanswered like any other traffic.
  const auto refuse = [this](Reason why) { return upload_ ? nak("ERR", why) : std::string_view{}; };
  if (frame_overflow_) return refuse(Reason::kTooLong);
  const auto len = cobs_decode(std::span<const std::uint8_t>(frame_.data(), frame_len_), frame_);
  if (!len) return refuse(Reason::kMalformed);
  ChunkFrame frame;
  switch (parse_chunk_frame(std::span<const std::uint8_t>(frame_.data(), *len), frame)) {
    case ChunkFrameError::kNone:
      break;
    case ChunkFrameError::kCrc:
      return refuse(Reason::kChecksum);
    case ChunkFrameError::kType:
      return refuse(Reason::kUnknownCommand);
    case ChunkFrameError::kShort:
      return refuse(Reason::kMalformed);
  }
  constexpr std::string_view cmd = "CHUNK";
  if (!unlocked(now_ns)) return nak(cmd, Reason::kLocked);
  if (!upload_) return nak(cmd, Reason::kNoUpload);
  return accept_chunk(frame.seq, frame.payload, UploadState::Framing::kBinary, now_ns);
}

std::string_view MaintenanceServer::accept_chunk(std::uint32_t seq,
                                                 std::span<const std::uint8_t> data,
                                                 UploadState::Framing framing,
                                                 std::int64_t now_ns) {
  constexpr std::string_view cmd = "CHUNK";
  char seq_buf[16], num[16];
  const auto text = [](char* b, std::size_t cap, std::uint64_t v) {
    const auto r = std::to_chars(b, b + cap, v);
    return std::string_view(b, static_cast<std::size_t>(r.ptr - b));
  };
  const std::string_view seq_text = text(seq_buf, sizeof seq_buf, seq);
  if (upload_->framing != UploadState::Framing::kUnset && upload_->framing != framing)
    return nak(cmd, Reason::kMalformed,
               upload_->framing == UploadState::Framing::kText ? "text" : "binary");
  if (seq < upload_->next_seq) {
    // Already written (its ACK was lost): acknowledge again, write nothing.
    unlocked_at_ns_ = now_ns;
    return ack(cmd, {seq_text});
  }
  if (seq > upload_->next_seq)
    return nak(cmd, Reason::kSequence, text(num, sizeof num, upload_->next_seq));
  const std::size_t chunk_bytes =
      framing == UploadState::Framing::kText ? kMaxChunkBytes : kMaxBinaryChunkBytes;
  if (upload_->received + data.size() > upload_->size) return nak(cmd, Reason::kSize);
  // Every chunk but the last is full: chunk numbers then always mean the same file offsets.
  if (data.size() != chunk_bytes && upload_->received + data.size() != upload_->size)
    return nak(cmd, Reason::kSize, text(num, sizeof num, upload_->received));
  const StoreError e = store_.append(data);
  if (e != StoreError::kNone) {
    drop_upload();  // the staging file is in an unknown state: start again
    return nak(cmd, Reason::kStore, to_string(e));
  }
  upload_->framing = framing;
  upload_->running.update(data);
  upload_->received += data.size();
  ++upload_->next_seq;
  unlocked_at_ns_ = now_ns;
  return ack(cmd, {seq_text});
}

std::string_view MaintenanceServer::upload_commit(std::int64_t now_ns) {
  constexpr std::string_view cmd = "COMMIT";
  if (!upload_) return nak(cmd, Reason::kNoUpload);
  char num[24];
  const auto num_text = [&num](std::uint64_t v) {
    const auto r = std::to_chars(num, num + sizeof num, v);
    return std::string_view(num, static_cast<std::size_t>(r.ptr - num));
  };
  if (upload_->received != upload_->size) {
    // Not an error of the file: the host may still send the missing chunks.
    return nak(cmd, Reason::kSize, num_text(upload_->received));
  }
  Sha256 copy = upload_->running;
  if (copy.finish() != upload_->sha) {
    drop_upload();
    return nak(cmd, Reason::kSha256);
  }
  const FileKind kind = upload_->kind;
  std::string why;
  if (backend_.check_upload(kind, store_.staging_path(kind), &why) != Reason::kOk) {
    drop_upload();
    for (char& c : why)
      if (c < 0x20 || c > 0x7e || std::string_view(",*$!\\^~").find(c) != std::string_view::npos)
        c = ' ';
    if (why.size() > 80) why.resize(80);
    return nak(cmd, Reason::kBadValue, why);
  }
  const StoreError e = store_.commit(upload_->sha);
  const std::uint64_t size = upload_->size;
  drop_upload();
  if (e == StoreError::kSha256) return nak(cmd, Reason::kSha256);
  if (e != StoreError::kNone) return nak(cmd, Reason::kStore, to_string(e));
  unlocked_at_ns_ = now_ns;
  const std::string_view reply = ack(cmd, {to_string(kind), num_text(size)});
  backend_.committed(kind);
  return reply;
}

}  // namespace lps::protocol
