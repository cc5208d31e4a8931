#include "log_ring.hpp"

#include "lcm_log.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <unistd.h>

namespace dp {

LogRing::LogRing(size_t capacity) : buf_(capacity, 0), scratch_(16384, 0) {}

LogRing::~LogRing() { close(); }

bool LogRing::open(const std::string &path, std::string &err) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) {
        err = "cannot write " + path + ": " + std::strerror(errno);
        return false;
    }
    stop_ = false;
    th_ = std::thread([this] { run(); });
    return true;
}

void LogRing::put(const void *p, size_t n) {
    const uint8_t *s = static_cast<const uint8_t *>(p);
    const size_t cap = buf_.size();
    while (n > 0) {
        uint64_t h = head_.load(std::memory_order_relaxed);
        uint64_t free_b = cap - (h - tail_.load(std::memory_order_acquire));
        if (free_b == 0) {   // full: wait for the writer, never drop
            ++waits_;
            timespec ts{0, 50000};
            nanosleep(&ts, nullptr);
            continue;
        }
        const size_t pos = size_t(h % cap);
        size_t m = n < free_b ? n : size_t(free_b);
        if (m > cap - pos) m = cap - pos;
        std::memcpy(buf_.data() + pos, s, m);
        head_.store(h + m, std::memory_order_release);
        s += m;
        n -= m;
    }
}

void LogRing::write(int64_t utime, const std::string &channel, const void *data, uint32_t len) {
    if (fd_ < 0) return;
    uint8_t h[28];
    lcm_event_header(h, events_, utime, static_cast<uint32_t>(channel.size()), len);
    put(h, sizeof h);
    put(channel.data(), channel.size());
    put(data, len);
    ++events_;
}

void LogRing::run() {
    const size_t cap = buf_.size();
    for (;;) {
        const bool stopping = stop_.load(std::memory_order_acquire);
        const uint64_t h = head_.load(std::memory_order_acquire);
        uint64_t t = tail_.load(std::memory_order_relaxed);
        if (t == h) {
            if (stopping) break;
            timespec ts{0, 1000000};
            nanosleep(&ts, nullptr);
            continue;
        }
        const size_t pos = size_t(t % cap);
        size_t n = size_t(h - t);
        if (n > cap - pos) n = cap - pos;
        const ssize_t w = ::write(fd_, buf_.data() + pos, n);
        if (w > 0) {
            tail_.store(t + uint64_t(w), std::memory_order_release);
        } else if (w < 0 && errno != EINTR) {
            errors_.fetch_add(1);
            tail_.store(t + n, std::memory_order_release);   // a full disk: counted, the run goes on
        }
    }
}

void LogRing::close() {
    if (fd_ < 0) return;
    stop_.store(true, std::memory_order_release);
    if (th_.joinable()) th_.join();
    ::fsync(fd_);
    ::close(fd_);
    fd_ = -1;
}

}  // namespace dp
