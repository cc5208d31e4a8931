// Writer of LCM log files (the lcm-logger / lcm.EventLog format).
//
// Each event: int32 sync 0xEDA1DA01, int64 event number, int64 timestamp [us],
// int32 channel length, int32 data length, channel bytes, data bytes; all
// big-endian (lcm/eventlog.c). Events are written through a buffer and the
// file is flushed every `flush_every` events, so a killed process loses at
// most that many.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace dp {

// The 28-byte header of one lcm-logger event (sync word, event number, timestamp [us], channel
// length, data length; big-endian, lcm/eventlog.c). Shared by this writer and host/hil's log ring.
inline void lcm_event_header(uint8_t h[28], uint64_t eventnum, int64_t utime, uint32_t channel_len, uint32_t len) {
    auto put = [](uint8_t *p, uint64_t v, int bytes) {
        for (int i = 0; i < bytes; ++i) p[i] = static_cast<uint8_t>(v >> (8 * (bytes - 1 - i)));
    };
    put(h, 0xEDA1DA01u, 4);
    put(h + 4, eventnum, 8);
    put(h + 12, static_cast<uint64_t>(utime), 8);
    put(h + 20, channel_len, 4);
    put(h + 24, len, 4);
}

class LcmLogWriter {
public:
    LcmLogWriter() = default;
    ~LcmLogWriter() { close(); }
    LcmLogWriter(const LcmLogWriter &) = delete;
    LcmLogWriter &operator=(const LcmLogWriter &) = delete;

    bool open(const std::string &path);
    void close();
    bool is_open() const { return f_ != nullptr; }
    // Encode an lcm-gen C++ message and append it.
    template <class Msg>
    bool write(const std::string &channel, int64_t utime, const Msg &msg) {
        const int n = msg.getEncodedSize();
        buf_.resize(static_cast<size_t>(n));
        if (msg.encode(buf_.data(), 0, n) != n) return false;
        return write_raw(channel, utime, buf_.data(), static_cast<uint32_t>(n));
    }
    bool write_raw(const std::string &channel, int64_t utime, const void *data, uint32_t len);
    uint64_t events() const { return events_; }
    uint64_t bytes() const { return bytes_; }
    uint64_t errors() const { return errors_; }
    int flush_every = 1000;

private:
    std::FILE *f_ = nullptr;
    std::vector<uint8_t> buf_;
    uint64_t events_ = 0, bytes_ = 0, errors_ = 0;
};

}  // namespace dp
