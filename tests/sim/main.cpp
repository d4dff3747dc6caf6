// embody-sim: many simulated users in one process against an embody-server on this machine.
// The main thread keeps the clock (ramp, settle, window, stop), prints a progress line every
// second and reads the server's /metrics; one or two worker threads (shards, each with an
// io_context of its own) run the users' coroutines and a pacer that sends their poses.
#include "process_stats.hpp"
#include <sys/resource.h>
#include <unistd.h>

#include <boost/asio/co_spawn.hpp>
#include <boost/asio/io_context.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include "chaos_run.hpp"
#include "metrics_scrape.hpp"
#include "report.hpp"
#include "user_session.hpp"

namespace net = boost::asio;
using namespace embody::sim;

namespace {

double cpu_seconds() { return embody::process_cpu_seconds(); }

double rss_bytes() { return static_cast<double>(embody::process_resident_bytes()); }

double load_average() {
  double l[1] = {-1};
  return getloadavg(l, 1) == 1 ? l[0] : -1;
}

void progress(SimShared& sh, double t, const char* phase, uint64_t& last_snapshots, uint64_t& last_poses,
              uint64_t& last_in, uint64_t& last_out) {
  const auto& c = sh.counters;
  const uint64_t snaps = c.snapshots.load(), poses = c.poses.load(), in = c.bytes_in.load(), out = c.bytes_out.load();
  const int64_t connected = c.connected.load();
  const double per_user = connected > 0 ? static_cast<double>(snaps - last_snapshots) / connected : 0.0;
  std::fprintf(stderr,
               "[sim] %6.1fs %-7s connected %lld/%zu  snap/user/s %5.1f  poses/s %6llu  in %6.1f MB/s  out %5.2f MB/s"
               "  latency(1s) p50 %5.2f p99 %6.2f max %6.2f ms  errors %llu  disc %llu  late %llu\n",
               t, phase, static_cast<long long>(connected), sh.options.users, per_user,
               static_cast<unsigned long long>(poses - last_poses), (in - last_in) / 1e6, (out - last_out) / 1e6,
               sh.recent.percentile_ms(0.5), sh.recent.percentile_ms(0.99), sh.recent.max_ms(),
               static_cast<unsigned long long>(c.errors.load()), static_cast<unsigned long long>(c.disconnects.load()),
               static_cast<unsigned long long>(c.late_sends.load()));
  sh.recent.clear();
  last_snapshots = snaps;
  last_poses = poses;
  last_in = in;
  last_out = out;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> args(argv + 1, argv + argc);
  if (chaos::wants_chaos(args)) return chaos::chaos_main(args);  // issue 13's chaos mode
  auto parsed = parse_options(args);
  if (!parsed.options) {
    std::fputs(parsed.message.c_str(), parsed.exit_code ? stderr : stdout);
    return parsed.exit_code;
  }
  SimShared sh;
  sh.options = *parsed.options;
  const SimOptions& o = sh.options;
  for (const auto& spec : o.motions) {
    std::string error;
    auto m = make_motion(spec, error);
    if (!m) {
      std::fprintf(stderr, "embody-sim: --motion %s\n", error.c_str());
      return 2;
    }
    sh.motions.push_back(std::move(m));
  }
  std::vector<SimUser> users(o.users);
  for (size_t i = 0; i < users.size(); ++i) {
    users[i].index = i;
    users[i].room = i % o.rooms;
  }

  ServerSamples server;
  auto scrape = [&](std::optional<MetricValues>& into) {
    std::string error;
    into = scrape_metrics(o.url, error);
    if (!into) server.errors.push_back(error);
  };
  scrape(server.baseline);
  if (!server.baseline) {
    std::fprintf(stderr, "embody-sim: cannot read http://%s:%u/metrics: %s\n", o.url.host.c_str(), o.url.port,
                 server.errors.back().c_str());
    return 1;
  }

  // The users: one coroutine each, dealt round-robin to the shards (one thread each).
  std::vector<std::unique_ptr<net::io_context>> contexts;
  std::vector<std::unique_ptr<Shard>> shards;
  for (unsigned t = 0; t < o.threads; ++t) {
    contexts.push_back(std::make_unique<net::io_context>(1));
    shards.push_back(std::make_unique<Shard>(sh, *contexts.back()));
  }
  std::atomic<size_t> finished{0};
  auto escaped = [&sh](const std::string& who, std::exception_ptr e) {
    if (!e) return;
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      sh.problems.add(who + ": escaped: " + x.what());
    }
    sh.counters.errors.fetch_add(1);
  };
  sh.t0 = Clock::now();
  for (auto& u : users)
    shards[u.index % shards.size()]->spawn_user(u, [&, i = u.index](std::exception_ptr e) {
      escaped("user " + std::to_string(i), e);
      finished.fetch_add(1);
    });
  for (auto& s : shards) s->spawn_pacer([&](std::exception_ptr e) { escaped("pacer", e); });
  std::vector<std::thread> threads;
  for (auto& c : contexts) threads.emplace_back([&ioc = *c] { ioc.run(); });

  // The clock: ramp + settle, the window, then stop and wait (at most 5 s) for every user's bye.
  // The window starts when the ramp and settle are over and lasts `duration` from its actual start
  // (a slow /metrics answer must not eat into it).
  const double begin_at = o.ramp + o.settle;
  double end_at = begin_at + o.duration;
  uint64_t ls = 0, lp = 0, li = 0, lo = 0;
  RunTimes times;
  double cpu_begin = 0;
  Clock::time_point window_begin{}, window_end{};
  int second = 1;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - sh.t0).count(); };
  while (elapsed() < end_at) {
    const double next_event = std::min<double>(second, window_begin == Clock::time_point{} ? begin_at : end_at);
    std::this_thread::sleep_until(sh.t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(next_event)));
    const double t = elapsed();
    if (window_begin == Clock::time_point{} && t >= begin_at) {
      window_begin = Clock::now();
      cpu_begin = cpu_seconds();
      sh.window_begin_ns = sh.since_t0(window_begin);
      scrape(server.begin);
      // CPU and memory are read from the scrape: the window is counted from its answer.
      const auto answered = Clock::now();
      if (answered - window_begin > std::chrono::milliseconds(500))
        sh.problems.add("/metrics took " +
                        std::to_string(std::chrono::duration<double>(answered - window_begin).count()) +
                        " s to answer at the window's start");
      end_at = std::chrono::duration<double>(answered - sh.t0).count() + o.duration;
      window_begin = answered;
      sh.window_begin_ns = sh.since_t0(window_begin);
      cpu_begin = cpu_seconds();
    }
    if (t >= second) {
      if (!o.quiet) progress(sh, elapsed(), t < o.ramp ? "ramp" : t < begin_at ? "settle" : "measure", ls, lp, li, lo);
      ++second;
    }
  }
  window_end = Clock::now();
  sh.window_end_ns = sh.since_t0(window_end);
  times.sim_cpu_s = cpu_seconds() - cpu_begin;
  scrape(server.end);
  times.window_s = std::chrono::duration<double>(window_end - window_begin).count();
  times.sim_rss_bytes = rss_bytes();
  times.load_average = load_average();
  sh.stopping = true;
  const auto give_up = Clock::now() + std::chrono::seconds(5);
  while (finished.load() < users.size() && Clock::now() < give_up)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (finished.load() < users.size())
    sh.problems.add(std::to_string(users.size() - finished.load()) + " users did not finish within 5 s of the stop");
  for (auto& c : contexts) c->stop();
  for (auto& t : threads) t.join();
  for (auto& s : shards) s->flush_counters();

  const auto report = build_report(sh, users, server, times);
  const std::string text = report.dump(2);
  if (!o.json_path.empty()) {
    std::ofstream out(o.json_path);
    out << text << "\n";
  }
  std::cout << text << std::endl;
  const bool clean = report["connected"].get<uint64_t>() == o.users && report["errors"].get<uint64_t>() == 0 &&
                     report["disconnects"].get<uint64_t>() == 0;
  return clean ? 0 : 3;
}
