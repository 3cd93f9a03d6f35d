#pragma once
// The context that decides whether two results compare (issue 17, item 5): the machine, its CPU
// model and frequency governor, the load average, the build (compiler, type, source commit).
// Recorded in every summary.json, reproduce.json and validate.json; the report prints it.
#include "harness/util/json.hpp"

namespace adequa {

// host, arch, system, cpu (model name), hardware_threads, cpu_mhz (current, first core; absent
// when /proc/cpuinfo gives none), governor ("performance", ..., or "unavailable" when the kernel
// exposes no cpufreq, as in most VMs), load_average [1, 5, 15 min] now, compiler, build_type,
// commit ("" outside a git checkout).
json machine_context();

// /proc/loadavg's three averages; an empty array where it cannot be read.
json load_average();

}  // namespace adequa
