#pragma once
// Progress of a long reproduction: which step runs (study, mapping, run k/n) and an estimate of
// the time left from the runs done so far, drawn on stderr with the Progress bar (silent when
// stderr is not a terminal).
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "harness/exec/observer.hpp"
#include "harness/util/progress.hpp"

namespace adequa::report {

// Estimates the time left from measured run times. A run not yet timed is estimated by the mean
// run time of the same study and mapping, else of the same study's other mappings (the frame
// counts are the same; the mappings differ less than the algorithms do), else it is unknown.
class RunEta {
 public:
  struct Session {
    std::string study, mode;
    int runs = 0;  // runs this invocation still has to do in this session
  };
  struct Estimate {
    double seconds = 0;  // over the runs that could be estimated
    int unknown_runs = 0;  // runs of studies with no timed run yet (not in seconds)
    std::vector<std::string> unknown_studies;
  };

  void add(Session s) { sessions_.push_back(std::move(s)); }
  std::size_t find(const std::string& study, const std::string& mode) const;  // npos when absent
  void set_runs(std::size_t session, int runs) { sessions_.at(session).runs = runs; }
  const Session& session(std::size_t i) const { return sessions_.at(i); }
  void run_done(const std::string& study, const std::string& mode, double seconds);

  // Time left while session `current` has done `done` of its runs and the running one has taken
  // `elapsed_s` and done `fraction` of its frames (0..1); later sessions in full.
  Estimate remaining(std::size_t current, int done, double elapsed_s, double fraction) const;

  // "ratslam multicore run 3/20 · all: ~1 h 05 min left (+ hoofr: not timed yet)"
  std::string label(std::size_t current, int run_index, int runs_total, const Estimate& e) const;

 private:
  double per_run(const std::string& study, const std::string& mode, bool* known) const;
  std::vector<Session> sessions_;
  struct Timed {
    std::string study, mode;
    double s;
  };
  std::vector<Timed> timed_;
};

// The reproduce pipeline's progress line for one session (one mapping): an Observer that ticks a
// Progress bar per frame and puts the step and the overall estimate in its label.
class SessionProgress final : public Observer {
 public:
  SessionProgress(RunEta& eta, std::size_t session, int first_run, int runs, std::int64_t frames_per_run, bool enabled);
  ~SessionProgress() override;
  SessionProgress(const SessionProgress&) = delete;
  SessionProgress& operator=(const SessionProgress&) = delete;
  void on_run_begin(int run) override;
  void on_frame_end(int run, std::int64_t frame) override;
  void on_run_end(const RunInfo& info) override;

 private:
  void relabel();
  void close_timed_run();
  bool pending_ = false;  // the last run completed and its time is not counted yet
  RunEta& eta_;
  std::size_t session_;
  int first_run_, runs_, run_ = 0, done_ = 0;
  std::int64_t frames_per_run_, frames_in_run_ = 0;
  std::chrono::steady_clock::time_point run_t0_, last_label_;
  std::unique_ptr<Progress> bar_;
};

}  // namespace adequa::report
