// The codec against the driver's shared test vectors (docs/protocol_vectors.txt
// at the repository root, path from --vectors=): the same file the Python codec tests read, so
// both sides agree byte for byte.
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "../src/core/cobs.h"
#include "../src/core/crc16.h"
#include "../src/core/protocol.h"
#include "check.h"

using namespace trident;
using Bytes = std::vector<uint8_t>;

namespace {

Bytes unhex(const std::string &s) {
  Bytes out;
  for (size_t i = 0; i + 1 < s.size(); i += 2) {
    out.push_back(static_cast<uint8_t>(std::stoul(s.substr(i, 2), nullptr, 16)));
  }
  return out;
}

std::string hex(const uint8_t *p, size_t n) {
  static const char *digits = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s += digits[p[i] >> 4];
    s += digits[p[i] & 15];
  }
  return s;
}
std::string hex(const Bytes &b) { return hex(b.data(), b.size()); }

std::vector<std::string> split(const std::string &s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, sep)) out.push_back(item);
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

struct Record {
  int line;
  std::vector<std::string> cols;  // cols[0] is the kind
};

const std::vector<Record> &records() {
  static std::vector<Record> recs;
  static bool loaded = false;
  if (loaded) return recs;
  loaded = true;
  const std::string path = check::option("vectors");
  std::ifstream in(path);
  if (!in) {
    check::fail(__FILE__, __LINE__, "cannot open vectors file '" + path + "' (--vectors=)");
    return recs;
  }
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    recs.push_back({number, split(line, '|')});
  }
  return recs;
}

std::vector<const Record *> of_kind(const std::string &kind, size_t columns) {
  std::vector<const Record *> out;
  for (const auto &r : records()) {
    if (r.cols[0] != kind) continue;
    if (r.cols.size() != columns + 1) {
      check::fail(__FILE__, __LINE__, "line " + std::to_string(r.line) + ": bad column count");
      continue;
    }
    out.push_back(&r);
  }
  if (out.empty()) check::fail(__FILE__, __LINE__, "no '" + kind + "' records in the file");
  return out;
}

// Feed bytes to a deframer; collect packets (re-encoded as packet hex) and rejected frames.
struct StreamResult {
  std::vector<std::string> packets;
  std::vector<proto::RxError> errors;
};
StreamResult deframe(proto::Deframer &d, const Bytes &input) {
  StreamResult r;
  proto::Packet p;
  for (uint8_t b : input) {
    const auto res = d.push(b, &p);
    if (res == proto::Deframer::Result::kPacket) {
      uint8_t raw[proto::kMaxPacket];
      const size_t n = proto::encode_packet(p.type, p.seq, p.payload, p.len, raw);
      r.packets.push_back(hex(raw, n));
    } else if (res == proto::Deframer::Result::kError) {
      r.errors.push_back(d.last_error());
    }
  }
  return r;
}

// Sets message fields from "name=value" text; records names it did not find.
struct Setter {
  std::map<std::string, std::string> values;
  std::string where;
  const std::string *take(const char *name) {
    auto it = values.find(name);
    if (it == values.end()) {
      check::fail(__FILE__, __LINE__, where + ": field " + name + " missing in the vector");
      return nullptr;
    }
    return &it->second;
  }
  template <class T> void operator()(const char *name, T &v) {
    const std::string *s = take(name);
    if (s == nullptr) return;
    if constexpr (std::is_same_v<T, float>) {
      v = std::strtof(s->c_str(), nullptr);
    } else if constexpr (std::is_signed_v<T>) {
      v = static_cast<T>(std::strtoll(s->c_str(), nullptr, 10));
    } else {
      v = static_cast<T>(std::strtoull(s->c_str(), nullptr, 10));
    }
    values.erase(name);
  }
  void bytes(const char *name, uint8_t *data, uint8_t &len, size_t cap) {
    const std::string *s = take(name);
    if (s == nullptr) return;
    const Bytes b = unhex(*s);
    CHECK(b.size() <= cap);
    len = static_cast<uint8_t>(b.size());
    std::copy(b.begin(), b.end(), data);
    values.erase(name);
  }
};

// Compares decoded fields with the vector's text, bit-exactly.
struct Checker {
  std::map<std::string, std::string> values;
  std::string where;
  template <class T> void operator()(const char *name, T &v) {
    T want{};
    Setter s{values, where};
    s(name, want);
    if (!(want == v)) {
      check::fail(__FILE__, __LINE__, where + ": decoded " + name + " = " + std::to_string(v) +
                                          ", vector says " + values[name]);
    }
  }
  void bytes(const char *name, uint8_t *data, uint8_t &len, size_t cap) {
    uint8_t want[proto::kMaxPayload];
    uint8_t want_len = 0;
    Setter s{values, where};
    s.bytes(name, want, want_len, cap);
    if (!(want_len == len && std::equal(want, want + len, data))) {
      check::fail(__FILE__, __LINE__, where + ": decoded " + name + " differs");
    }
  }
};

std::map<std::string, std::string> parse_fields(const std::string &text) {
  std::map<std::string, std::string> out;
  for (const auto &item : split(text, ';')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    out[item.substr(0, eq)] = eq == std::string::npos ? "" : item.substr(eq + 1);
  }
  return out;
}

template <class M> void check_message(const Record &r) {
  const std::string where = "msg " + r.cols[1];
  const uint16_t seq = static_cast<uint16_t>(std::stoul(r.cols[3]));
  // Encode: fields -> packet and frame.
  M msg;
  Setter set{parse_fields(r.cols[4]), where};
  msg.visit(set);
  if (!set.values.empty()) {
    check::fail(__FILE__, __LINE__, where + ": vector field " + set.values.begin()->first +
                                        " unknown to the C++ layout");
  }
  uint8_t payload[proto::kMaxPayload];
  const size_t plen = proto::encode_payload(msg, payload);
  uint8_t packet[proto::kMaxPacket];
  const size_t n = proto::encode_packet(static_cast<uint8_t>(M::kType), seq, payload, plen,
                                        packet);
  if (hex(packet, n) != r.cols[5]) {
    check::fail(__FILE__, __LINE__, where + ": packet " + hex(packet, n) + " != " + r.cols[5]);
  }
  uint8_t frame[proto::kMaxFrame];
  const size_t fn = proto::encode_message(msg, seq, frame, sizeof frame);
  if (hex(frame, fn) != r.cols[6]) {
    check::fail(__FILE__, __LINE__, where + ": frame " + hex(frame, fn) + " != " + r.cols[6]);
  }
  // Decode: frame -> exactly one packet -> the fields.
  proto::Deframer d;
  proto::Packet p;
  int packets = 0;
  for (uint8_t b : unhex(r.cols[6])) {
    if (d.push(b, &p) == proto::Deframer::Result::kPacket) ++packets;
  }
  CHECK_EQ(packets, 1);
  CHECK_EQ(p.type, static_cast<uint8_t>(M::kType));
  CHECK_EQ(p.seq, seq);
  M back;
  if (!proto::decode_payload(p.payload, p.len, &back)) {
    check::fail(__FILE__, __LINE__, where + ": payload does not fit the layout");
    return;
  }
  Checker cmp{parse_fields(r.cols[4]), where};
  back.visit(cmp);
}

}  // namespace

TEST(vectors_crc16_matches) {
  for (const Record *r : of_kind("crc", 2)) {
    const Bytes data = unhex(r->cols[1]);
    const uint16_t want = static_cast<uint16_t>(std::stoul(r->cols[2], nullptr, 16));
    CHECK_EQ(crc16(data.data(), data.size()), want);
  }
}

TEST(vectors_cobs_encodes_and_decodes) {
  for (const Record *r : of_kind("cobs", 2)) {
    const Bytes raw = unhex(r->cols[1]);
    Bytes enc(cobs_max_encoded(raw.size()));
    enc.resize(cobs_encode(raw.data(), raw.size(), enc.data(), enc.size()));
    if (hex(enc) != r->cols[2]) {
      check::fail(__FILE__, __LINE__, "line " + std::to_string(r->line) + ": encoded " + hex(enc));
    }
    const Bytes want_enc = unhex(r->cols[2]);
    Bytes dec(want_enc.size() + 1);
    const long n = cobs_decode(want_enc.data(), want_enc.size(), dec.data(), dec.size());
    CHECK(n >= 0);
    dec.resize(n < 0 ? 0 : static_cast<size_t>(n));
    CHECK(dec == raw);
  }
}

TEST(vectors_every_message_encodes_and_decodes_byte_exactly) {
  int checked = 0;
  for (const Record *r : of_kind("msg", 6)) {
    switch (static_cast<proto::MsgType>(std::stoul(r->cols[2], nullptr, 16))) {
      case proto::MsgType::kHello: check_message<proto::Hello>(*r); break;
      case proto::MsgType::kHeartbeat: check_message<proto::Heartbeat>(*r); break;
      case proto::MsgType::kEnable: check_message<proto::Enable>(*r); break;
      case proto::MsgType::kDisable: check_message<proto::Disable>(*r); break;
      case proto::MsgType::kEstop: check_message<proto::Estop>(*r); break;
      case proto::MsgType::kPulse: check_message<proto::PulseCmd>(*r); break;
      case proto::MsgType::kGains: check_message<proto::Gains>(*r); break;
      case proto::MsgType::kConfig: check_message<proto::Config>(*r); break;
      case proto::MsgType::kTelemetry: check_message<proto::Telemetry>(*r); break;
      case proto::MsgType::kVersion: check_message<proto::Version>(*r); break;
      case proto::MsgType::kFwHeartbeat: check_message<proto::FwHeartbeat>(*r); break;
      case proto::MsgType::kAck: check_message<proto::Ack>(*r); break;
      case proto::MsgType::kNack: check_message<proto::Nack>(*r); break;
      case proto::MsgType::kPulseEvent: check_message<proto::PulseEventMsg>(*r); break;
      case proto::MsgType::kLog: check_message<proto::Log>(*r); break;
      default:
        check::fail(__FILE__, __LINE__, "msg " + r->cols[1] + ": type unknown to C++");
        continue;
    }
    ++checked;
  }
  CHECK(checked >= 15);  // every type at least once
}

TEST(vectors_bad_frames_are_rejected_with_the_right_kind) {
  for (const Record *r : of_kind("bad", 3)) {
    proto::Deframer d;
    const StreamResult res = deframe(d, unhex(r->cols[2]));
    CHECK(res.packets.empty());
    CHECK_EQ(res.errors.size(), 1u);
    const std::string kind = r->cols[3];
    const proto::RxError want = kind == "crc" ? proto::RxError::kCrc
                                : kind == "cobs" ? proto::RxError::kCobs
                                                 : proto::RxError::kLength;
    if (res.errors.size() == 1 && res.errors[0] != want) {
      check::fail(__FILE__, __LINE__, "bad " + r->cols[1] + ": wrong error kind");
    }
  }
}

TEST(vectors_streams_resynchronise_in_one_piece_and_byte_by_byte) {
  for (const Record *r : of_kind("stream", 4)) {
    const Bytes input = unhex(r->cols[2]);
    std::vector<std::string> want;
    if (r->cols[3] != "-") want = split(r->cols[3], ',');
    const size_t errors = std::stoul(r->cols[4]);
    // The firmware's deframer is byte-driven; feed it whole, then in 20-byte BLE-like chunks.
    proto::Deframer whole;
    const StreamResult a = deframe(whole, input);
    CHECK(a.packets == want);
    CHECK_EQ(a.errors.size(), errors);
    CHECK_EQ(whole.stats().errors(), errors);
    proto::Deframer chunked;
    StreamResult b;
    for (size_t i = 0; i < input.size(); i += 20) {
      const Bytes part(input.begin() + i, input.begin() + std::min(input.size(), i + 20));
      StreamResult part_res = deframe(chunked, part);
      b.packets.insert(b.packets.end(), part_res.packets.begin(), part_res.packets.end());
      b.errors.insert(b.errors.end(), part_res.errors.begin(), part_res.errors.end());
    }
    CHECK(b.packets == want);
    CHECK_EQ(b.errors.size(), errors);
    if (a.packets != want) check::fail(__FILE__, __LINE__, "stream " + r->cols[1]);
  }
}
