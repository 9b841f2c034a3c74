#include "protocol.hpp"

#include <cstring>

namespace ckm {

size_t payload_size(uint8_t type) {
  switch (static_cast<MsgType>(type)) {
    case MsgType::kSetpoint: return kSetpointPayload;
    case MsgType::kStatus: return kStatusPayload;
    case MsgType::kCommand: return kCommandPayload;
    case MsgType::kAck: return kAckPayload;
    case MsgType::kNak: return kNakPayload;
  }
  return 0;
}

uint16_t crc16(const uint8_t* data, size_t n) {
  uint16_t crc = 0xFFFF;
  for (size_t i = 0; i < n; ++i) {
    crc ^= static_cast<uint16_t>(data[i]) << 8;
    for (int bit = 0; bit < 8; ++bit) {
      crc = (crc & 0x8000) ? static_cast<uint16_t>((crc << 1) ^ 0x1021) : static_cast<uint16_t>(crc << 1);
    }
  }
  return crc;
}

size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t code_at = 0, o = 1;
  uint8_t code = 1;
  bool full_block_last = false;
  for (size_t i = 0; i < n; ++i) {
    full_block_last = false;
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code_at = o++;
        code = 1;
        full_block_last = true;
      }
    }
  }
  if (full_block_last) return o - 1;  // a 254-byte run that ends the data ends the frame (canonical)
  out[code_at] = code;
  return o;
}

int cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t out_capacity) {
  size_t i = 0, o = 0;
  while (i < n) {
    const uint8_t code = in[i];
    if (code == 0) return -1;
    const size_t end = i + code;
    if (end > n) return -1;
    for (size_t k = i + 1; k < end; ++k) {
      if (in[k] == 0 || o >= out_capacity) return -1;
      out[o++] = in[k];
    }
    i = end;
    if (code < 0xFF && i < n) {
      if (o >= out_capacity) return -1;
      out[o++] = 0;
    }
  }
  return static_cast<int>(o);
}

void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}

void put_u32(uint8_t* p, uint32_t v) {
  for (int k = 0; k < 4; ++k) p[k] = static_cast<uint8_t>(v >> (8 * k));
}

void put_f32(uint8_t* p, float v) {
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  put_u32(p, bits);
}

uint16_t get_u16(const uint8_t* p) { return static_cast<uint16_t>(p[0] | (p[1] << 8)); }

float get_f32(const uint8_t* p) {
  const uint32_t bits = static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 |
                        static_cast<uint32_t>(p[2]) << 16 | static_cast<uint32_t>(p[3]) << 24;
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}

size_t encode_frame(MsgType type, uint16_t sequence, const uint8_t* payload, size_t n, uint8_t* out) {
  uint8_t body[4 + kStatusPayload + 2];
  body[0] = kVersion;
  body[1] = static_cast<uint8_t>(type);
  put_u16(body + 2, sequence);
  std::memcpy(body + 4, payload, n);
  put_u16(body + 4 + n, crc16(body, 4 + n));
  const size_t m = cobs_encode(body, 4 + n + 2, out);
  out[m] = 0;
  return m + 1;
}

bool decode_frame(const uint8_t* frame, size_t n, Message* msg) {
  uint8_t raw[kMaxFrame];
  const int m = cobs_decode(frame, n, raw, sizeof raw);
  if (m < 6) return false;
  const size_t body = static_cast<size_t>(m) - 2;
  if (crc16(raw, body) != get_u16(raw + body)) return false;
  if (raw[0] != kVersion) return false;
  const size_t expected = payload_size(raw[1]);
  if (expected == 0 || body - 4 != expected) return false;
  msg->type = static_cast<MsgType>(raw[1]);
  msg->sequence = get_u16(raw + 2);
  msg->payload_length = expected;
  std::memcpy(msg->payload, raw + 4, expected);
  return true;
}

}  // namespace ckm
