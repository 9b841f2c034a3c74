// The PC <-> Teensy protocol of docs/protocol.md: COBS framing, CRC-16/CCITT-FALSE, message layouts.
// Portable C++17, no Arduino headers, no heap: every buffer is a fixed array.
#pragma once

#include <cstddef>
#include <cstdint>

namespace ckm {

constexpr uint8_t kVersion = 2;
constexpr int kNumSliders = 9;
constexpr size_t kMaxFrame = 512;  // a longer run without a delimiter is garbage

enum class MsgType : uint8_t { kSetpoint = 1, kStatus = 2, kCommand = 3, kAck = 4, kNak = 5 };
enum class Command : uint8_t {
  kEnable = 1, kDisable = 2, kHome = 3, kEstop = 4, kClearFault = 5, kZero = 6
};
enum class NakReason : uint8_t { kUnknownCommand = 1, kFaultLatched = 2, kNotHomed = 3, kBusy = 4 };

namespace fault {
constexpr uint16_t kWatchdog = 1;
constexpr uint16_t kEstop = 2;
constexpr uint16_t kOutOfTravel = 4;
constexpr uint16_t kTooFast = 8;
constexpr uint16_t kNotHomed = 16;
constexpr uint16_t kHomeFailed = 32;  // a switch did not close (or open) within its distance
}  // namespace fault

constexpr size_t kSetpointPayload = kNumSliders * 4 + 1;             // 9 f32, u8 valve
// 9 f32, u16 faults, u8 flags, u16 applied, u32 received, u32 bad, u16 end-stops, u16 home failed
constexpr size_t kStatusPayload = kNumSliders * 4 + 2 + 1 + 2 + 4 + 4 + 2 + 2;
constexpr size_t kCommandPayload = 1;
constexpr size_t kAckPayload = 3;
constexpr size_t kNakPayload = 4;

// The payload size of a message type, 0 for an unknown type.
size_t payload_size(uint8_t type);

uint16_t crc16(const uint8_t* data, size_t n);

// COBS without the delimiter. Returns the encoded length (at most n + n / 254 + 1 bytes in out).
size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out);
// Returns the decoded length, or -1 for an invalid frame (a zero byte, a block past the end).
int cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t out_capacity);

struct Message {
  MsgType type;
  uint16_t sequence;
  uint8_t payload[kStatusPayload];  // the largest payload
  size_t payload_length;
};

// A wire frame (delimiter included) into out; returns its length (out must hold kMaxFrame bytes).
size_t encode_frame(MsgType type, uint16_t sequence, const uint8_t* payload, size_t n, uint8_t* out);
// A message from one frame without its delimiter; false for anything invalid (COBS, CRC, version,
// type, length).
bool decode_frame(const uint8_t* frame, size_t n, Message* msg);

// Little-endian field access.
void put_u16(uint8_t* p, uint16_t v);
void put_u32(uint8_t* p, uint32_t v);
void put_f32(uint8_t* p, float v);
uint16_t get_u16(const uint8_t* p);
float get_f32(const uint8_t* p);

// Splits a byte stream at 0x00 delimiters; calls on_message for each valid message, counts bad frames.
class FrameReader {
 public:
  template <typename F>
  void feed(const uint8_t* data, size_t n, F&& on_message) {
    for (size_t i = 0; i < n; ++i) {
      const uint8_t b = data[i];
      if (b != 0) {
        if (length_ < kMaxFrame) {
          buffer_[length_++] = b;
        } else {
          overflow_ = true;
        }
        continue;
      }
      if (overflow_) {
        ++bad_frames;
      } else if (length_ > 0) {
        Message msg;
        if (decode_frame(buffer_, length_, &msg)) {
          ++good_frames;
          on_message(msg);
        } else {
          ++bad_frames;
        }
      }
      length_ = 0;
      overflow_ = false;
    }
  }
  uint32_t bad_frames = 0;
  uint32_t good_frames = 0;

 private:
  uint8_t buffer_[kMaxFrame];
  size_t length_ = 0;
  bool overflow_ = false;
};

}  // namespace ckm
