// The run's LCM log, written off the real-time thread.
//
// The cycle thread encodes each event (lcm-logger format: sync word, event
// number, timestamp, channel, data; big-endian, lcm/eventlog.c) into a
// preallocated byte ring; a writer thread drains it to the file with write(2)
// as it fills. Nothing is dropped: when the ring is full the cycle thread
// waits for the writer and counts the wait (`producer_waits`). A SIGKILL
// loses only what is still in the ring (the writer runs every millisecond)
// and leaves a readable file: LCM's readers stop at a truncated last event.
#pragma once
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace dp {

class LogRing {
public:
    explicit LogRing(size_t capacity = size_t(64) << 20);
    ~LogRing();
    LogRing(const LogRing &) = delete;
    LogRing &operator=(const LogRing &) = delete;

    bool open(const std::string &path, std::string &err);
    // Append one event (timestamp [us], channel, bytes). Never drops.
    void write(int64_t utime, const std::string &channel, const void *data, uint32_t len);
    // Encode an lcm-gen C++ message and append it.
    template <class Msg>
    void write_msg(int64_t utime, const std::string &channel, const Msg &msg) {
        const int n = msg.getEncodedSize();
        if (scratch_.size() < size_t(n)) scratch_.resize(size_t(n));
        msg.encode(scratch_.data(), 0, n);
        write(utime, channel, scratch_.data(), uint32_t(n));
    }
    // Drain, flush to the file and stop the writer.
    void close();
    uint64_t events() const { return events_; }
    uint64_t bytes() const { return head_.load(); }
    uint64_t producer_waits() const { return waits_; }
    uint64_t write_errors() const { return errors_.load(); }

private:
    void put(const void *p, size_t n);
    void run();
    std::vector<uint8_t> buf_;
    std::vector<uint8_t> scratch_;
    std::atomic<uint64_t> head_{0}, tail_{0};
    std::atomic<bool> stop_{false};
    std::atomic<uint64_t> errors_{0};
    uint64_t events_ = 0, waits_ = 0;
    int fd_ = -1;
    std::thread th_;
};

}  // namespace dp
