#include "harness/report/eta.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "harness/report/reproduce_log.hpp"

namespace adequa::report {

std::size_t RunEta::find(const std::string& study, const std::string& mode) const {
  for (std::size_t i = 0; i < sessions_.size(); ++i)
    if (sessions_[i].study == study && sessions_[i].mode == mode) return i;
  return std::string::npos;
}

void RunEta::run_done(const std::string& study, const std::string& mode, double seconds) { timed_.push_back({study, mode, seconds}); }

double RunEta::per_run(const std::string& study, const std::string& mode, bool* known) const {
  double same = 0, study_sum = 0;
  int n_same = 0, n_study = 0;
  for (const auto& t : timed_) {
    if (t.study != study) continue;
    study_sum += t.s, ++n_study;
    if (t.mode == mode) same += t.s, ++n_same;
  }
  *known = n_study > 0;
  return n_same ? same / n_same : n_study ? study_sum / n_study : 0.0;
}

RunEta::Estimate RunEta::remaining(std::size_t current, int done, double elapsed_s, double fraction) const {
  Estimate e;
  auto unknown = [&](const Session& s, int runs) {
    e.unknown_runs += runs;
    if (std::find(e.unknown_studies.begin(), e.unknown_studies.end(), s.study) == e.unknown_studies.end()) e.unknown_studies.push_back(s.study);
  };
  for (std::size_t i = current; i < sessions_.size(); ++i) {
    const Session& s = sessions_[i];
    bool known = false;
    double r = per_run(s.study, s.mode, &known);
    int left = i == current ? std::max(0, s.runs - done) : s.runs;
    if (left <= 0) continue;
    if (i == current) {
      // The running run: what its mean leaves, or, before any run of the study is timed, its own
      // rate so far (elapsed / fraction of its frames done).
      double this_run = known ? std::max(0.0, r - elapsed_s) : fraction > 0 ? elapsed_s / fraction - elapsed_s : -1;
      if (this_run < 0) {
        unknown(s, left);
        continue;
      }
      e.seconds += this_run;
      --left;
      if (!known && left > 0) r = elapsed_s / fraction, known = true;  // the same run's rate stands for the others
    }
    if (!known) unknown(s, left);
    else e.seconds += r * left;
  }
  return e;
}

std::string RunEta::label(std::size_t current, int run_index, int runs_total, const Estimate& e) const {
  const Session& s = sessions_.at(current);
  std::string l = fmt::format("{} {} run {}/{}", s.study, s.mode, run_index + 1, runs_total);
  if (e.unknown_runs > 0 && e.seconds <= 0) return l + fmt::format(" · all: time left unknown ({} runs not timed yet)", e.unknown_runs);
  l += " · all: ~" + human_duration(e.seconds) + " left";
  if (e.unknown_runs > 0) l += fmt::format(" (+ {} runs of {} not timed yet)", e.unknown_runs, fmt::join(e.unknown_studies, ", "));
  return l;
}

SessionProgress::SessionProgress(RunEta& eta, std::size_t session, int first_run, int runs, std::int64_t frames_per_run, bool enabled)
    : eta_(eta), session_(session), first_run_(first_run), runs_(runs), frames_per_run_(frames_per_run) {
  bar_ = std::make_unique<Progress>("", std::uint64_t(std::max(0, runs - first_run)) * std::uint64_t(std::max<std::int64_t>(1, frames_per_run)), "frames", enabled);
}

void SessionProgress::relabel() {
  if (session_ == std::string::npos) return;  // not a planned session: a bar without the overall estimate
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_t0_).count();
  double frac = frames_per_run_ > 0 ? double(frames_in_run_) / double(frames_per_run_) : 0;
  bar_->set_label(eta_.label(session_, run_, runs_, eta_.remaining(session_, done_, elapsed, frac)));
}

SessionProgress::~SessionProgress() { close_timed_run(); }

void SessionProgress::close_timed_run() {
  if (!pending_ || session_ == std::string::npos) return;
  pending_ = false;
  const RunEta::Session& s = eta_.session(session_);
  eta_.run_done(s.study, s.mode, std::chrono::duration<double>(std::chrono::steady_clock::now() - run_t0_).count());
}

void SessionProgress::on_run_begin(int run) {
  // A run's time is counted up to the next run's start (or the session's end), so that what the
  // algorithm does between runs (end_run: its outputs and plots; the next run's blocks) is in it.
  close_timed_run();
  run_ = run;
  frames_in_run_ = 0;
  run_t0_ = last_label_ = std::chrono::steady_clock::now();
  relabel();
}

void SessionProgress::on_frame_end(int, std::int64_t) {
  ++frames_in_run_;
  auto now = std::chrono::steady_clock::now();
  if (now - last_label_ > std::chrono::milliseconds(500)) {
    last_label_ = now;
    relabel();
  }
  bar_->tick();
}

void SessionProgress::on_run_end(const RunInfo& info) {
  pending_ = info.complete;
  ++done_;
  if (info.run + 1 >= runs_ || !info.complete) bar_->finish();
}

}  // namespace adequa::report
