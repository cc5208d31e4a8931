// A small ordered JSON writer for transport.json (values counted by the run).
#pragma once
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

namespace dp {

class Json {
public:
    Json &num(const std::string &k, double v) {
        char b[64];
        if (!std::isfinite(v)) return raw(k, "null");
        std::snprintf(b, sizeof b, "%.6g", v);
        return raw(k, b);
    }
    Json &fix(const std::string &k, double v, int digits) {
        char b[64];
        if (!std::isfinite(v)) return raw(k, "null");
        std::snprintf(b, sizeof b, "%.*f", digits, v);
        return raw(k, b);
    }
    Json &i(const std::string &k, int64_t v) { return raw(k, std::to_string(v)); }
    Json &b(const std::string &k, bool v) { return raw(k, v ? "true" : "false"); }
    Json &s(const std::string &k, const std::string &v) { return raw(k, quote(v)); }
    Json &obj(const std::string &k, const Json &j) { return raw(k, j.str()); }
    Json &raw(const std::string &k, const std::string &v) {
        kv_.emplace_back(k, v);
        return *this;
    }
    std::string str(int indent = 0) const {
        std::string pad(size_t(indent + 2), ' '), out = "{";
        for (size_t n = 0; n < kv_.size(); ++n) {
            out += (n ? ",\n" : "\n") + pad + quote(kv_[n].first) + ": ";
            out += reindent(kv_[n].second, indent + 2);
        }
        out += kv_.empty() ? "}" : "\n" + std::string(size_t(indent), ' ') + "}";
        return out;
    }
    static std::string quote(const std::string &s) {
        std::string o = "\"";
        for (char c : s) {
            if (c == '"' || c == '\\') {
                o += '\\';
                o += c;
            } else if (static_cast<unsigned char>(c) < 0x20) {
                char b[8];
                std::snprintf(b, sizeof b, "\\u%04x", c);
                o += b;
            } else {
                o += c;
            }
        }
        return o + "\"";
    }

private:
    static std::string reindent(const std::string &v, int indent) {
        std::string o;
        for (char c : v) {
            o += c;
            if (c == '\n') o += std::string(size_t(indent), ' ');
        }
        return o;
    }
    std::vector<std::pair<std::string, std::string>> kv_;
};

}  // namespace dp
