#include "lcm_log.hpp"

namespace dp {

bool LcmLogWriter::open(const std::string &path) {
    close();
    f_ = std::fopen(path.c_str(), "wb");
    events_ = bytes_ = errors_ = 0;
    return f_ != nullptr;
}

void LcmLogWriter::close() {
    if (f_) {
        std::fflush(f_);
        std::fclose(f_);
        f_ = nullptr;
    }
}

bool LcmLogWriter::write_raw(const std::string &channel, int64_t utime, const void *data, uint32_t len) {
    if (!f_) return false;
    uint8_t h[28];
    lcm_event_header(h, events_, utime, static_cast<uint32_t>(channel.size()), len);
    const bool ok = std::fwrite(h, 1, sizeof h, f_) == sizeof h &&
                    std::fwrite(channel.data(), 1, channel.size(), f_) == channel.size() &&
                    std::fwrite(data, 1, len, f_) == len;
    if (!ok) {
        ++errors_;
        return false;
    }
    ++events_;
    bytes_ += sizeof h + channel.size() + len;
    if (flush_every > 0 && events_ % static_cast<uint64_t>(flush_every) == 0) std::fflush(f_);
    return true;
}

}  // namespace dp
