#include "harness/exec/recorders.hpp"

#include <sstream>

#include <fmt/format.h>

#include "harness/util/fs.hpp"
#include "harness/util/json.hpp"

namespace adequa {

// ---- CSV --------------------------------------------------------------------------------

CsvRecorder::CsvRecorder(std::filesystem::path dir, bool write_complete) : dir_(std::move(dir)), write_complete_(write_complete) {}

const char* CsvRecorder::header() { return "run,frame,block,unit,start_ns,end_ns,bytes,device_ns\n"; }

void CsvRecorder::on_run_begin(int) {
  std::lock_guard lk(mu_);
  current_.clear();
}

void CsvRecorder::on_block_end(const BlockEvent& e) {
  if (e.warmup) return;
  std::lock_guard lk(mu_);
  fmt::format_to(std::back_inserter(current_), "{},{},{},{},{},{},,{}\n", e.run, e.frame, e.block->id, e.unit->id(), e.start_ns,
                 e.end_ns, e.device_ns >= 0 ? std::to_string(e.device_ns) : std::string());
}

void CsvRecorder::on_transfer_end(const TransferEvent& e) {
  if (e.warmup) return;
  std::lock_guard lk(mu_);
  fmt::format_to(std::back_inserter(current_), "{},{},{},{}->{},{},{},{},\n", e.run, e.frame, e.label(), e.from_space, e.to_space,
                 e.start_ns, e.end_ns, e.bytes);
}

void CsvRecorder::on_run_end(const RunInfo& info) {
  std::lock_guard lk(mu_);
  if (info.complete) {
    complete_ += current_;
    last_ = current_;
    if (write_complete_) write_file_atomic(dir_ / "records.csv", std::string(header()) + complete_);
  } else {
    write_file_atomic(dir_ / "records.partial.csv",
                      fmt::format("# partial: run {} interrupted after {} of {} frames; not in records.csv\n", info.run,
                                  info.frames_done, info.frames_planned) +
                          header() + current_);
  }
  current_.clear();
}

// ---- statistics ---------------------------------------------------------------------------

void StatsRecorder::on_run_begin(int) {
  std::lock_guard lk(mu_);
  run_blocks_.clear();
  run_xfers_.clear();
  run_frames_.clear();
  run_frame_ms_.clear();
  run_frame_span_ms_.clear();
}

void StatsRecorder::on_block_end(const BlockEvent& e) {
  if (e.warmup) return;
  std::lock_guard lk(mu_);
  add_block_sample(e.block->id, e.block->group, e.unit->id(), e.unit->kind(), e.frame, e.start_ns, e.end_ns, e.device_ns);
}

void StatsRecorder::add_block_sample(const std::string& id, const std::string& group, const std::string& unit, const std::string& kind,
                                     std::int64_t frame, std::int64_t start_ns, std::int64_t end_ns, std::int64_t device_ns) {
  auto& s = run_blocks_[id];
  s.unit = unit;
  s.kind = kind;
  s.group = group;
  double ms = double(end_ns - start_ns) * 1e-6;
  s.ms.push_back(ms);
  if (device_ns >= 0) s.device_ms.push_back(double(device_ns) * 1e-6);
  auto& fa = run_frames_[frame];
  fa.busy_ms += ms;
  if (fa.first < 0 || start_ns < fa.first) fa.first = start_ns;
  fa.last = std::max(fa.last, end_ns);
}

void StatsRecorder::on_transfer_end(const TransferEvent& e) {
  if (e.warmup) return;
  std::lock_guard lk(mu_);
  add_transfer_sample(e.label(), e.frame, e.start_ns, e.end_ns, e.bytes);
}

void StatsRecorder::add_transfer_sample(const std::string& label, std::int64_t frame, std::int64_t start_ns, std::int64_t end_ns,
                                        std::uint64_t bytes) {
  auto& s = run_xfers_[label];
  double ms = double(end_ns - start_ns) * 1e-6;
  s.ms.push_back(ms);
  s.bytes.push_back(double(bytes));
  auto& fa = run_frames_[frame];
  fa.busy_ms += ms;
  if (fa.first < 0 || start_ns < fa.first) fa.first = start_ns;
  fa.last = std::max(fa.last, end_ns);
}

void StatsRecorder::on_frame_end(int, std::int64_t frame) {
  std::lock_guard lk(mu_);
  close_frame(frame);
}

void StatsRecorder::close_frame(std::int64_t frame) {
  auto it = run_frames_.find(frame);
  if (it == run_frames_.end()) return;
  run_frame_ms_.push_back(it->second.busy_ms);
  run_frame_span_ms_.push_back(double(it->second.last - it->second.first) * 1e-6);
  run_frames_.erase(it);
}

void StatsRecorder::on_run_end(const RunInfo& info) {
  std::lock_guard lk(mu_);
  close_run(info.complete);
}

void StatsRecorder::close_run(bool complete) {
  if (!complete) return;  // an interrupted run is reported, never averaged in
  ++runs_counted_;
  for (auto& [id, s] : run_blocks_) {
    auto& d = blocks_[id];
    d.unit = s.unit;
    d.kind = s.kind;
    d.group = s.group;
    d.ms.insert(d.ms.end(), s.ms.begin(), s.ms.end());
    d.device_ms.insert(d.device_ms.end(), s.device_ms.begin(), s.device_ms.end());
  }
  for (auto& [id, s] : run_xfers_) {
    auto& d = xfers_[id];
    d.ms.insert(d.ms.end(), s.ms.begin(), s.ms.end());
    d.bytes.insert(d.bytes.end(), s.bytes.begin(), s.bytes.end());
  }
  frame_ms_.insert(frame_ms_.end(), run_frame_ms_.begin(), run_frame_ms_.end());
  frame_span_ms_.insert(frame_span_ms_.end(), run_frame_span_ms_.begin(), run_frame_span_ms_.end());
}

void StatsRecorder::replay_records(const std::string& csv, const std::map<std::string, std::string>& block_group,
                                   const std::map<std::string, std::string>& unit_kind) {
  std::lock_guard lk(mu_);
  std::istringstream in(csv);
  std::string line;
  int current = -1;
  auto begin_run = [&] {
    run_blocks_.clear();
    run_xfers_.clear();
    run_frames_.clear();
    run_frame_ms_.clear();
    run_frame_span_ms_.clear();
  };
  auto end_run = [&] {
    std::vector<std::int64_t> frames;
    for (const auto& [f, a] : run_frames_) frames.push_back(f);
    for (auto f : frames) close_frame(f);
    close_run(true);
  };
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("run,", 0) == 0) continue;
    std::vector<std::string> c;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) c.push_back(cell);
    while (c.size() < 8) c.push_back("");
    int run = std::stoi(c[0]);
    if (run != current) {
      if (current >= 0) end_run();
      begin_run();
      current = run;
    }
    std::int64_t frame = std::stoll(c[1]), t0 = std::stoll(c[4]), t1 = std::stoll(c[5]);
    if (c[2].rfind("xfer:", 0) == 0) {
      add_transfer_sample(c[2], frame, t0, t1, c[6].empty() ? 0 : std::stoull(c[6]));
    } else {
      auto g = block_group.find(c[2]);
      auto k = unit_kind.find(c[3]);
      add_block_sample(c[2], g == block_group.end() ? c[2] : g->second, c[3], k == unit_kind.end() ? "" : k->second, frame, t0, t1,
                       c[7].empty() ? -1 : std::stoll(c[7]));
    }
  }
  if (current >= 0) end_run();
  begin_run();
}

json StatsRecorder::to_json() const {
  std::lock_guard lk(mu_);
  json j;
  j["runs_counted"] = runs_counted_;
  j["blocks"] = json::object();
  for (const auto& [id, s] : blocks_) {
    json b{{"unit", s.unit}, {"kind", s.kind}, {"group", s.group}, {"time_ms", adequa::to_json(compute_stats(s.ms))}};
    if (!s.device_ms.empty()) b["device_ms"] = adequa::to_json(compute_stats(s.device_ms));
    j["blocks"][id] = b;
  }
  j["transfers"] = json::object();
  for (const auto& [id, s] : xfers_)
    j["transfers"][id] = {{"time_ms", adequa::to_json(compute_stats(s.ms))}, {"bytes", adequa::to_json(compute_stats(s.bytes))}};
  j["frame_ms"] = adequa::to_json(compute_stats(frame_ms_));
  j["frame_span_ms"] = adequa::to_json(compute_stats(frame_span_ms_));
  return j;
}

json StatsRecorder::profile_json() const {
  std::lock_guard lk(mu_);
  json j;
  j["format"] = "adequa.profile/1";
  j["blocks"] = json::object();
  for (const auto& [id, s] : blocks_) {
    SampleStats st = compute_stats(s.ms);
    json t{{"mean", st.mean}, {"std", st.std}, {"n", st.n}, {"median", st.median}, {"p95", st.p95}, {"min", st.min}, {"max", st.max}};
    json b;
    b["group"] = s.group;
    b["time_ms"][s.kind] = t;
    j["blocks"][id] = b;
  }
  return j;
}

// ---- Chrome trace ----------------------------------------------------------------------------

void TraceRecorder::on_run_begin(int) {
  std::lock_guard lk(mu_);
  run_start_ = events_.size();
}

int TraceRecorder::track(const std::string& name) {
  auto it = tracks_.find(name);
  if (it != tracks_.end()) return it->second;
  int id = int(track_names_.size()) + 1;
  tracks_.emplace(name, id);
  track_names_.push_back(name);
  return id;
}

void TraceRecorder::on_block_end(const BlockEvent& e) {
  std::lock_guard lk(mu_);
  if (count_ >= max_events_) {
    ++dropped_;
    return;
  }
  int tid = track(e.unit->id());
  fmt::format_to(std::back_inserter(events_),
                 "{}{{\"name\":\"{}\",\"cat\":\"{}\",\"ph\":\"X\",\"pid\":1,\"tid\":{},\"ts\":{:.3f},\"dur\":{:.3f},"
                 "\"args\":{{\"run\":{},\"frame\":{}}}}}",
                 count_ ? ",\n" : "", e.block->id, e.warmup ? "warmup" : "block", tid, double(e.start_ns) * 1e-3,
                 double(e.end_ns - e.start_ns) * 1e-3, e.run, e.frame);
  ++count_;
}

void TraceRecorder::on_transfer_end(const TransferEvent& e) {
  std::lock_guard lk(mu_);
  if (count_ >= max_events_) {
    ++dropped_;
    return;
  }
  int tid = track("link " + e.from_space + "->" + e.to_space);
  fmt::format_to(std::back_inserter(events_),
                 "{}{{\"name\":\"{}\",\"cat\":\"transfer\",\"ph\":\"X\",\"pid\":1,\"tid\":{},\"ts\":{:.3f},\"dur\":{:.3f},"
                 "\"args\":{{\"run\":{},\"frame\":{},\"bytes\":{}}}}}",
                 count_ ? ",\n" : "", e.label(), tid, double(e.start_ns) * 1e-3, double(e.end_ns - e.start_ns) * 1e-3, e.run, e.frame,
                 e.bytes);
  ++count_;
}

void TraceRecorder::load_previous(const std::filesystem::path& file) {
  json t = load_json_file(file);
  std::map<int, std::string> names;
  for (const auto& e : t.value("traceEvents", json::array()))
    if (e.value("ph", "") == "M" && e.value("name", "") == "thread_name") names[e.value("tid", 0)] = e["args"].value("name", "");
  std::lock_guard lk(mu_);
  for (auto e : t.value("traceEvents", json::array())) {
    if (e.value("ph", "") != "X") continue;
    e["tid"] = track(names[e.value("tid", 0)]);
    events_ += (count_ ? ",\n" : "") + e.dump();
    ++count_;
  }
}

void TraceRecorder::write(const std::filesystem::path& file) const {
  std::string out;
  {
    std::lock_guard lk(mu_);
    out = render(0);
  }
  write_file_atomic(file, out);
}

std::string TraceRecorder::run_trace() const {
  std::lock_guard lk(mu_);
  return render(run_start_);
}

std::string TraceRecorder::render(std::size_t from) const {
  std::string_view events = std::string_view(events_).substr(std::min(from, events_.size()));
  if (events.rfind(",\n", 0) == 0) events.remove_prefix(2);
  std::string out = "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n";
  out += "{\"name\":\"process_name\",\"ph\":\"M\",\"pid\":1,\"tid\":0,\"args\":{\"name\":\"adequa\"}}";
  for (std::size_t i = 0; i < track_names_.size(); ++i) {
    out += fmt::format(",\n{{\"name\":\"thread_name\",\"ph\":\"M\",\"pid\":1,\"tid\":{},\"args\":{{\"name\":{}}}}}", i + 1,
                       json(track_names_[i]).dump());
    out += fmt::format(",\n{{\"name\":\"thread_sort_index\",\"ph\":\"M\",\"pid\":1,\"tid\":{},\"args\":{{\"sort_index\":{}}}}}", i + 1, i + 1);
  }
  if (!events.empty()) {
    out += ",\n";
    out += events;
  }
  out += "\n]}\n";
  return out;
}

}  // namespace adequa
