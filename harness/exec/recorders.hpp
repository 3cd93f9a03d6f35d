#pragma once
// The standard observers: the CSV recorder (records.csv), the statistics accumulator
// (summary.json's per-block figures) and the Chrome trace writer (trace.json, one track per
// unit). Warm-up frames are executed but not recorded. Only complete runs enter records.csv and
// the statistics; an interrupted run's records go to records.partial.csv, marked as such.
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "harness/exec/observer.hpp"
#include "harness/util/json.hpp"
#include "harness/util/stats.hpp"

namespace adequa {

// records.csv columns: run,frame,block,unit,start_ns,end_ns,bytes,device_ns. Transfers are rows
// whose block is "xfer:<from>-><to>:<block>.<port>" and unit "<from>-><to>", with bytes set.
// The file is rewritten atomically after every complete run, so an interruption keeps every
// completed run's rows — unless `write_complete` is false: run_session commits each run itself
// (runs/run-NNNN/) and derives records.csv from the committed runs.
class CsvRecorder final : public Observer {
 public:
  explicit CsvRecorder(std::filesystem::path dir, bool write_complete = true);
  void on_run_begin(int run) override;
  void on_run_end(const RunInfo& info) override;
  void on_block_end(const BlockEvent& e) override;
  void on_transfer_end(const TransferEvent& e) override;
  static const char* header();
  // --resume: the rows of the runs completed before (records.csv without its header).
  void set_previous_rows(std::string rows) { complete_ = std::move(rows); }
  // The rows (no header) of the last complete run, and of every complete run.
  const std::string& last_run_rows() const { return last_; }
  const std::string& complete_rows() const { return complete_; }

 private:
  std::filesystem::path dir_;
  bool write_complete_;
  std::mutex mu_;
  std::string complete_, current_, last_;
};

class StatsRecorder final : public Observer {
 public:
  void on_run_begin(int run) override;
  void on_run_end(const RunInfo& info) override;
  void on_block_end(const BlockEvent& e) override;
  void on_transfer_end(const TransferEvent& e) override;
  void on_frame_end(int run, std::int64_t frame) override;

  // {"blocks": {id: {"unit", "kind", "group", "time_ms": stats, "device_ms": stats?}},
  //  "transfers": {label: {"bytes": stats, "time_ms": stats}},
  //  "frame_ms": stats (sum of block and transfer times per frame),
  //  "frame_span_ms": stats (first start to last end per frame), "runs_counted": n}
  json to_json() const;
  // Per block, per unit kind: the measured time as a Profile entry.
  json profile_json() const;

  // --resume: feeds the rows of an earlier records.csv as complete runs (group and kind of each
  // block and unit looked up by id).
  void replay_records(const std::string& csv_text, const std::map<std::string, std::string>& block_group,
                      const std::map<std::string, std::string>& unit_kind);

 private:
  void add_block_sample(const std::string& id, const std::string& group, const std::string& unit, const std::string& kind,
                        std::int64_t frame, std::int64_t start_ns, std::int64_t end_ns, std::int64_t device_ns);
  void add_transfer_sample(const std::string& label, std::int64_t frame, std::int64_t start_ns, std::int64_t end_ns, std::uint64_t bytes);
  void close_frame(std::int64_t frame);
  void close_run(bool complete);

  struct Series {
    std::string unit, kind, group;
    std::vector<double> ms, device_ms;
  };
  struct XferSeries {
    std::vector<double> ms, bytes;
  };
  struct FrameAcc {
    double busy_ms = 0;
    std::int64_t first = -1, last = -1;
  };
  mutable std::mutex mu_;
  std::map<std::string, Series> blocks_, run_blocks_;
  std::map<std::string, XferSeries> xfers_, run_xfers_;
  std::map<std::int64_t, FrameAcc> run_frames_;
  std::vector<double> frame_ms_, frame_span_ms_, run_frame_ms_, run_frame_span_ms_;
  int runs_counted_ = 0;
};

// Chrome trace JSON ("traceEvents", complete "X" events in µs; one thread per unit and one per
// link, named by metadata events). Written by write(); opens in Perfetto and chrome://tracing.
class TraceRecorder final : public Observer {
 public:
  explicit TraceRecorder(std::size_t max_events = 2'000'000) : max_events_(max_events) {}
  void on_run_begin(int run) override;
  void on_block_end(const BlockEvent& e) override;
  void on_transfer_end(const TransferEvent& e) override;
  void write(const std::filesystem::path& file) const;
  // The events of the current (or last) run alone, as a trace file of their own (its tracks named).
  std::string run_trace() const;
  std::size_t dropped() const { return dropped_; }
  // --resume: keeps the events of an earlier trace.json.
  void load_previous(const std::filesystem::path& file);

 private:
  int track(const std::string& name);
  std::string render(std::size_t from) const;
  std::size_t run_start_ = 0;
  mutable std::mutex mu_;
  std::map<std::string, int> tracks_;
  std::vector<std::string> track_names_;
  std::string events_;
  std::size_t count_ = 0, max_events_, dropped_ = 0;
};

}  // namespace adequa
