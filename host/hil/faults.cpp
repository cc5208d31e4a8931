#include "faults.hpp"

#include <cmath>
#include <cstdlib>

namespace dp {

namespace {
struct Name {
    Fault f;
    const char *s;
};
const Name kNames[] = {
    {Fault::Drop, "drop"},         {Fault::Duplicate, "duplicate"}, {Fault::Stale, "stale"},
    {Fault::Truncate, "truncate"}, {Fault::Corrupt, "corrupt"},     {Fault::Overlong, "overlong"},
    {Fault::Nan, "nan"},           {Fault::Pause, "pause"},         {Fault::Restart, "restart"},
    {Fault::Spike, "spike"},       {Fault::Freeze, "freeze"},       {Fault::Bias, "bias"},
    {Fault::Delay, "delay"},       {Fault::PlantRestart, "plant_restart"}, {Fault::Stall, "stall"},
    {Fault::StallBurst, "stall_burst"}, {Fault::Drift, "drift"},  {Fault::Sigstop, "sigstop"}, {Fault::Hold, "hold"},
};
}  // namespace

const char *fault_name(Fault f) {
    for (const auto &n : kNames)
        if (n.f == f) return n.s;
    return "none";
}

bool fault_from_name(const std::string &s, Fault *f) {
    for (const auto &n : kNames)
        if (s == n.s) {
            *f = n.f;
            return true;
        }
    return false;
}

const std::vector<Fault> &all_faults() {
    static const std::vector<Fault> v = [] {
        std::vector<Fault> r;
        for (const auto &n : kNames) r.push_back(n.f);
        return r;
    }();
    return v;
}

std::vector<Fault> random_kinds(const std::string &transport) {
    std::vector<Fault> v = {Fault::Drop, Fault::Duplicate, Fault::Stale, Fault::Truncate, Fault::Corrupt,
                            Fault::Overlong, Fault::Nan, Fault::Spike};
    if (transport == "can") v.erase(v.begin() + 5);   // no over-long classic CAN frame
    return v;
}

std::string kind_refused(Fault f, const std::string &transport, bool owns_controller, bool knows_pid) {
    if (f == Fault::Overlong && transport == "can")
        return "a classic CAN frame carries at most 8 data bytes, so no over-long frame can be put on a bus "
               "(use truncate for a short frame, corrupt for a damaged one)";
    if (f == Fault::Restart && !owns_controller)
        return "restart kills and starts the controller process, and this host did not start it "
               "(no --controller ... given: the controller runs elsewhere, e.g. on its board)";
    if (f == Fault::Sigstop && !owns_controller && !knows_pid)
        return "sigstop stops the controller process with SIGSTOP, and this host did not start it "
               "(no --controller ... and no --stop-pid given: stop the process where it runs, e.g. kill -STOP on its machine)";
    return "";
}

// the kinds whose KIND@CYCLE:ARG sets a duration, a count or a force (dualarm_vdc/links/faults.py: KINDS)
bool takes_arg(Fault f) {
    switch (f) {
    case Fault::Pause: case Fault::Restart: case Fault::Spike: case Fault::Freeze: case Fault::Bias:
    case Fault::Delay: case Fault::Stall: case Fault::StallBurst: case Fault::Drift: case Fault::Sigstop:
    case Fault::Hold:
        return true;
    default:
        return false;
    }
}

bool FaultPlan::add(const std::string &spec, std::string &err) {
    const size_t at = spec.find('@');
    Fault f;
    if (at == std::string::npos || !fault_from_name(spec.substr(0, at), &f)) {
        err = "--fault '" + spec + "': KIND@CYCLE[:ARG] with KIND one of";
        for (const auto &n : kNames) err += std::string(" ") + n.s;
        return false;
    }
    const std::string rest = spec.substr(at + 1);
    const size_t colon = rest.find(':');
    const std::string cyc = rest.substr(0, colon);
    char *end = nullptr;
    const long long k = std::strtoll(cyc.c_str(), &end, 10);
    if (cyc.empty() || *end != '\0' || k < 0) {
        err = "--fault '" + spec + "': CYCLE must be a non-negative integer";
        return false;
    }
    FaultAt fa;
    fa.kind = f;
    if (colon != std::string::npos) {
        if (!takes_arg(f)) {
            err = "--fault '" + spec + "': " + fault_name(f) + " takes no argument";
            return false;
        }
        const std::string a = rest.substr(colon + 1);
        fa.arg = std::strtod(a.c_str(), &end);
        const bool signed_arg = f == Fault::Bias || f == Fault::Spike || f == Fault::Drift;
        if (a.empty() || *end != '\0' || !std::isfinite(fa.arg) || !(fa.arg >= 0.0 || signed_arg)) {
            err = "--fault '" + spec + "': ARG must be a number (milliseconds, cycles or newtons)";
            return false;
        }
        fa.has_arg = true;
    }
    if (sched_.count(k)) {
        err = "--fault '" + spec + "': cycle " + std::to_string(k) + " already has a fault";
        return false;
    }
    sched_[k] = fa;
    return true;
}

void FaultPlan::set_random(double rate, const std::string &transport, uint64_t seed) {
    rate_ = rate;
    kinds_ = random_kinds(transport);
    rng_.seed(seed);
}

void FaultPlan::set_loss(double rate, uint64_t seed) {
    loss_ = rate;
    loss_rng_.seed(seed);
}

FaultAt FaultPlan::at(int64_t k) {
    FaultAt f;
    auto it = sched_.find(k);
    if (it != sched_.end()) {
        f = it->second;
        ++injected[fault_name(f.kind)];
        return f;
    }
    if (rate_ > 0.0 && k > 0) {
        std::uniform_real_distribution<double> u(0.0, 1.0);
        if (u(rng_) < rate_) {
            f.kind = kinds_[size_t(rng_() % kinds_.size())];
            ++injected[fault_name(f.kind)];
            ++injected_random[fault_name(f.kind)];
        }
    }
    return f;
}

bool FaultPlan::lost() {
    if (loss_ <= 0.0) return false;
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const bool l = u(loss_rng_) < loss_;
    lost_count += l;
    return l;
}

}  // namespace dp
