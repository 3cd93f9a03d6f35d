#include "harness/exec/executor.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "harness/util/error.hpp"
#include "harness/util/progress.hpp"
#include "harness/util/signal.hpp"

namespace adequa {

void ExecOptions::validate() const {
  if (model != "sync" && model != "async") throw InputError("--model", "\"" + model + "\"", "sync or async");
  if (runs < 1) throw InputError("--runs", std::to_string(runs), "at least 1 run");
  if (frames < 1) throw InputError("--frames", std::to_string(frames), "at least 1 frame");
  if (warmup < 0) throw InputError("--warmup", std::to_string(warmup), "0 or more frames");
  if (depth < 1) throw InputError("--depth", std::to_string(depth), "at least 1 frame in flight");
  if (first_run < 0 || first_run > runs) throw InputError("--resume", "first run " + std::to_string(first_run), "a run index within --runs");
}

namespace {
using Clock = std::chrono::steady_clock;

struct InputPort {
  std::string name;
  std::size_t producer;    // block index
  std::size_t out_port;    // index into the producer's outputs
  int delay;
  int copy = -1;           // index of the copy key when the edge crosses memory spaces
  const EdgeSpec* edge;
};

struct CopyKey {
  std::size_t producer, out_port;
  MemorySpace* dst;
  MemorySpace* src;
  const EdgeSpec* edge;  // first edge served
};

struct CopyState {
  std::mutex mu;
  std::int64_t frame = -1;  // frame whose copy this holds
  Buffer buffer;
};

struct Slot {
  std::vector<std::vector<Buffer>> outputs;  // [block][port]
  std::vector<std::unique_ptr<CopyState>> copies;
};
}  // namespace

struct Executor::Impl {
  Executor& ex;
  std::vector<std::size_t> order;
  std::vector<std::vector<std::string>> out_ports;  // [block] -> port names
  std::vector<std::vector<InputPort>> in_ports;     // [block]
  std::vector<CopyKey> copy_keys;
  int max_delay = 0;
  Buffer empty;
  std::vector<Slot> slots;
  Clock::time_point epoch;

  explicit Impl(Executor& e) : ex(e) {
    const Graph& g = ex.graph_;
    std::size_t n = g.blocks.size();
    order = g.topological_order();
    out_ports.resize(n);
    in_ports.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      for (const auto& [p, t] : g.blocks[i].outputs) out_ports[i].push_back(p);
    auto out_index = [&](std::size_t b, const std::string& port) {
      auto& v = out_ports[b];
      auto it = std::find(v.begin(), v.end(), port);
      if (it != v.end()) return std::size_t(it - v.begin());
      v.push_back(port);
      return v.size() - 1;
    };
    std::map<std::tuple<std::size_t, std::size_t, MemorySpace*>, int> keys;
    for (const auto& e : g.edges) {
      std::size_t from = g.index_of(e.from), to = g.index_of(e.to);
      InputPort ip{e.to_port, from, out_index(from, e.port), e.delay, -1, &e};
      MemorySpace* src = &ex.block_unit_[from]->memory();
      MemorySpace* dst = &ex.block_unit_[to]->memory();
      if (src != dst) {
        auto k = std::make_tuple(from, ip.out_port, dst);
        auto it = keys.find(k);
        if (it == keys.end()) {
          it = keys.emplace(k, int(copy_keys.size())).first;
          copy_keys.push_back({from, ip.out_port, dst, src, &e});
        }
        ip.copy = it->second;
      }
      in_ports[to].push_back(ip);
      max_delay = std::max(max_delay, e.delay);
    }
  }

  void make_slots(std::size_t count) {
    slots.clear();
    slots.resize(count);
    for (auto& s : slots) {
      s.outputs.resize(ex.graph_.blocks.size());
      for (std::size_t i = 0; i < s.outputs.size(); ++i) s.outputs[i].resize(out_ports[i].size());
      for (std::size_t k = 0; k < copy_keys.size(); ++k) s.copies.push_back(std::make_unique<CopyState>());
    }
  }

  std::int64_t now_ns() const { return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - epoch).count(); }

  // Copies (once per frame) the producer's buffer into the destination space. The event names
  // the edge whose consumer needed the copy first (`edge`), so a copy shared by a delayed and an
  // undelayed consumer is recorded under the one that made it, on that consumer's frame
  // (TransferEvent::edge: "the first edge the copy serves" is this one).
  Buffer& ensure_copy(int run, std::int64_t src_frame, std::int64_t consumer_frame, int key, bool warmup, const EdgeSpec* edge) {
    const CopyKey& ck = copy_keys[key];
    Slot& src_slot = slots[std::size_t(src_frame) % slots.size()];
    CopyState& cs = *slots[std::size_t(src_frame) % slots.size()].copies[key];
    std::lock_guard lk(cs.mu);
    if (cs.frame == src_frame) return cs.buffer;
    const Buffer& src = src_slot.outputs[ck.producer][ck.out_port];
    std::int64_t t0 = now_ns();
    if (ck.src->is_host()) {
      ck.dst->copy_from_host(src, cs.buffer);
    } else if (ck.dst->is_host()) {
      ck.src->copy_to_host(src, cs.buffer);
    } else {
      Buffer staging;
      ck.src->copy_to_host(src, staging);
      ck.dst->copy_from_host(staging, cs.buffer);
    }
    std::int64_t t1 = now_ns();
    cs.frame = src_frame;
    TransferEvent ev{run, consumer_frame, edge ? edge : ck.edge, ck.src->name(), ck.dst->name(), src.bytes, t0, t1, warmup};
    for (Observer* o : ex.observers_) o->on_transfer_end(ev);
    return cs.buffer;
  }

  void run_block(int run, std::size_t b, std::int64_t f, std::int64_t warmup_frames, BlockImpl& impl, BlockContext& ctx) {
    bool warm = f < warmup_frames;
    Slot& slot = slots[std::size_t(f) % slots.size()];
    auto& ins = ctx.inputs();
    for (std::size_t k = 0; k < in_ports[b].size(); ++k) {
      const InputPort& ip = in_ports[b][k];
      std::int64_t sf = f - ip.delay;
      Buffer* buf;
      if (sf < 0) {
        buf = &empty;
      } else if (ip.copy >= 0) {
        buf = &ensure_copy(run, sf, f, ip.copy, warm, ip.edge);
      } else {
        buf = &slots[std::size_t(sf) % slots.size()].outputs[ip.producer][ip.out_port];
      }
      ins[k].buffer = buf;
    }
    auto& outs = ctx.outputs();
    for (std::size_t k = 0; k < outs.size(); ++k) {
      outs[k].buffer = &slot.outputs[b][k];
      outs[k].buffer->bytes = 0;
    }
    ctx.bind(run, f);
    BlockEvent ev{run, f, &ex.graph_.blocks[b], ex.block_unit_[b], now_ns(), 0, -1, warm};
    for (Observer* o : ex.observers_) o->on_block_begin(ev);
    ev.start_ns = now_ns();
    impl.process(ctx);
    ev.end_ns = now_ns();
    ev.device_ns = ctx.device_ns();
    // In reverse order, so that observers bracket the block symmetrically: the first to see
    // on_block_begin (nearest the loop) is the last to see on_block_end, and the callgrind
    // toggle, added last, closes its window before other observers do their bookkeeping.
    for (auto it = ex.observers_.rbegin(); it != ex.observers_.rend(); ++it) (*it)->on_block_end(ev);
  }

  void bind_ports(std::size_t b, BlockContext& ctx) {
    ctx.inputs().clear();
    for (const auto& ip : in_ports[b]) ctx.inputs().push_back({ip.name, &empty});
    ctx.outputs().clear();
    for (const auto& p : out_ports[b]) ctx.outputs().push_back({p, nullptr});
  }
};

void require_executable(const Mapping& mapping, const std::string& where) {
  for (const auto& [blk, parts] : mapping.split) {
    std::vector<std::pair<std::string, double>> used;
    for (const auto& [unit, f] : parts)
      if (f > 1e-9) used.emplace_back(unit, f);
    auto a = mapping.assignment.find(blk);
    const std::string assigned = a == mapping.assignment.end() ? std::string() : a->second;
    if (used.size() > 1) {
      std::string parts_text;
      for (std::size_t i = 0; i < used.size(); ++i)
        parts_text += fmt::format("{}{} {:.4g} %", i == 0 ? "" : i + 1 == used.size() ? " and " : ", ", used[i].first, 100 * used[i].second);
      throw InputError(where + ": split." + blk, "a split of block " + blk + " between " + parts_text,
                       "every block wholly on one unit: the executor cannot divide a block's work between units "
                       "(`adequa partition --no-split` gives such a mapping)");
    }
    if (used.size() == 1 && used[0].first != assigned)
      throw InputError(where + ": split." + blk, "all of block " + blk + " given to " + used[0].first + " while assignment." + blk + " is " + assigned,
                       "a split that agrees with the assignment");
  }
}

Executor::Executor(const Graph& graph, const Platform& platform, const Mapping& mapping, BlockFactory factory)
    : graph_(graph), platform_(platform), mapping_(mapping), factory_(std::move(factory)) {
  graph_.validate(graph_.name.empty() ? "graph" : graph_.name);
  mapping_.validate(graph_, platform_);
  require_executable(mapping_, "mapping");
  std::set<std::string> used;
  for (const auto& [blk, unit] : mapping_.assignment) used.insert(unit);
  units_ = UnitRegistry::instance().make_units(platform_, &used);
  for (const auto& b : graph_.blocks) {
    const std::string& uid = mapping_.assignment.at(b.id);
    Unit* u = nullptr;
    for (auto& x : units_)
      if (x->id() == uid) u = x.get();
    block_unit_.push_back(u);
  }
  impl_ = std::make_unique<Impl>(*this);
}

Executor::~Executor() = default;

ExecOutcome Executor::execute(const ExecOptions& opt) {
  opt.validate();
  Impl& im = *impl_;
  im.epoch = Clock::now();
  const std::size_t n = graph_.blocks.size();
  const std::int64_t total = opt.warmup + opt.frames;
  const bool async = opt.model == "async";
  const int depth = async ? opt.depth : 1;
  ExecOutcome outcome;
  Progress progress(opt.label, std::uint64_t(total) * std::uint64_t(opt.runs - opt.first_run), "frames", opt.progress);

  for (int run = opt.first_run; run < opt.runs; ++run) {
    if (interrupt_requested()) {
      outcome.interrupted = true;
      break;
    }
    if (before_run) before_run(run);
    im.make_slots(std::size_t(depth + im.max_delay + 1));
    std::vector<std::unique_ptr<BlockImpl>> impls(n);
    std::vector<std::unique_ptr<BlockContext>> ctxs(n);
    for (std::size_t i = 0; i < n; ++i) {
      impls[i] = factory_(graph_.blocks[i], *block_unit_[i]);
      if (!impls[i]) throw std::logic_error("no implementation of block " + graph_.blocks[i].id + " for unit kind " + block_unit_[i]->kind());
      ctxs[i] = std::make_unique<BlockContext>(&graph_.blocks[i], block_unit_[i]);
      im.bind_ports(i, *ctxs[i]);
    }
    for (Observer* o : observers_) o->on_run_begin(run);
    std::int64_t done_frames = 0;
    bool stopped = false;

    if (!async) {
      for (std::size_t i = 0; i < n; ++i) impls[i]->prepare(*ctxs[i]);
      for (std::int64_t f = 0; f < total; ++f) {
        if (interrupt_requested()) {
          stopped = true;
          break;
        }
        for (std::size_t b : im.order) im.run_block(run, b, f, opt.warmup, *impls[b], *ctxs[b]);
        for (Observer* o : observers_) o->on_frame_end(run, f);
        done_frames = f + 1;
        progress.tick();
      }
    } else {
      // One worker per unit that hosts blocks; shared counters under one mutex.
      std::mutex mu;
      std::condition_variable cv;
      std::vector<std::int64_t> done(n, 0), next(n, 0);
      std::int64_t completed = 0;  // frames every block has finished
      std::exception_ptr error;
      bool stop = false;
      std::vector<std::vector<std::size_t>> unit_blocks(units_.size());
      std::vector<std::size_t> topo_pos(n);
      for (std::size_t k = 0; k < im.order.size(); ++k) topo_pos[im.order[k]] = k;
      for (std::size_t b : im.order)
        for (std::size_t u = 0; u < units_.size(); ++u)
          if (units_[u].get() == block_unit_[b]) unit_blocks[u].push_back(b);
      std::vector<std::vector<std::size_t>> preds(n);
      for (std::size_t b = 0; b < n; ++b)
        for (const auto& ip : im.in_ports[b]) preds[b].push_back(ip.producer);
      auto ready = [&](std::size_t b) {
        if (next[b] != done[b] || next[b] >= total) return false;
        std::int64_t f = next[b];
        if (f >= completed + depth) return false;
        for (const auto& ip : im.in_ports[b]) {
          std::int64_t need = f - ip.delay;
          if (need >= 0 && done[ip.producer] <= need) return false;
        }
        return true;
      };
      auto worker = [&](std::size_t u) {
        try {
          for (std::size_t b : unit_blocks[u]) impls[b]->prepare(*ctxs[b]);
          std::unique_lock lk(mu);
          for (;;) {
            if (stop) return;
            if (interrupt_requested()) {
              stop = true;
              cv.notify_all();
              return;
            }
            std::size_t pick = n;
            for (std::size_t b : unit_blocks[u])
              if (ready(b) && (pick == n || next[b] < next[pick])) pick = b;
            if (pick == n) {
              bool all_done = true;
              for (std::size_t b : unit_blocks[u]) all_done &= next[b] >= total;
              if (all_done) return;
              cv.wait_for(lk, std::chrono::milliseconds(50));
              continue;
            }
            std::int64_t f = next[pick]++;
            lk.unlock();
            im.run_block(run, pick, f, opt.warmup, *impls[pick], *ctxs[pick]);
            lk.lock();
            done[pick] = f + 1;
            std::int64_t c = *std::min_element(done.begin(), done.end());
            while (completed < c) {
              for (Observer* o : observers_) o->on_frame_end(run, completed);
              ++completed;
              progress.tick();
            }
            cv.notify_all();
          }
        } catch (...) {
          std::lock_guard lk2(mu);
          if (!error) error = std::current_exception();
          stop = true;
          cv.notify_all();
        }
      };
      std::vector<std::thread> threads;
      for (std::size_t u = 0; u < units_.size(); ++u)
        if (!unit_blocks[u].empty()) threads.emplace_back(worker, u);
      for (auto& t : threads) t.join();
      if (error) std::rethrow_exception(error);
      done_frames = completed;
      stopped = completed < total;
    }
    RunInfo info{run, total, done_frames, !stopped && done_frames == total};
    for (Observer* o : observers_) o->on_run_end(info);
    if (after_run) after_run(info);
    outcome.runs.push_back(info);
    if (stopped) {
      outcome.interrupted = true;
      break;
    }
  }
  progress.finish();
  return outcome;
}

}  // namespace adequa
