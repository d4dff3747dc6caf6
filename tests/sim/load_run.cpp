#include "load_run.hpp"

#include <boost/asio/io_context.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include <embody/os/process_stats.hpp>
#include "report.hpp"
#include "sim_clock.hpp"
#include "user_session.hpp"

namespace embody::sim {

namespace net = boost::asio;

namespace {

bool load_motions(SimShared& sh) {
  for (const auto& spec : sh.options.motions) {
    std::string error;
    auto m = make_motion(spec, error);
    if (!m) {
      std::fprintf(stderr, "embody-sim: --motion %s\n", error.c_str());
      return false;
    }
    sh.motions.push_back(std::move(m));
  }
  return true;
}

std::vector<SimUser> make_users(const SimOptions& o) {
  std::vector<SimUser> users(o.users);
  for (size_t i = 0; i < users.size(); ++i) {
    users[i].index = i;
    users[i].room = i % o.rooms;
    users[i].talker = is_talker(i, o.talkers);
  }
  return users;
}

// The shards: one io_context and one thread each; users are dealt to them round-robin.
class ShardPool {
 public:
  ShardPool(SimShared& sh, unsigned threads) : sh_(sh) {
    for (unsigned t = 0; t < threads; ++t) {
      contexts_.push_back(std::make_unique<net::io_context>(1));
      shards_.push_back(std::make_unique<Shard>(sh, *contexts_.back()));
    }
  }

  void start(std::vector<SimUser>& users) {
    for (auto& u : users)
      shards_[u.index % shards_.size()]->spawn_user(u, [this, i = u.index](std::exception_ptr e) {
        escaped("user " + std::to_string(i), e);
        finished_.fetch_add(1);
      });
    for (auto& s : shards_) s->spawn_pacer([this](std::exception_ptr e) { escaped("pacer", e); });
    for (auto& c : contexts_) threads_.emplace_back([&ioc = *c] { ioc.run(); });
  }

  // After the stop: every user's bye answered, or 5 s.
  void wait_for_users(size_t users) {
    const auto give_up = Clock::now() + std::chrono::seconds(5);
    while (finished_.load() < users && Clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (finished_.load() < users)
      sh_.problems.add(std::to_string(users - finished_.load()) + " users did not finish within 5 s of the stop");
  }

  void stop() {
    for (auto& c : contexts_) c->stop();
    for (auto& t : threads_) t.join();
    threads_.clear();
    for (auto& s : shards_) s->flush_counters();
  }

 private:
  // A coroutine that threw: counted and logged, never the end of the run.
  void escaped(const std::string& who, std::exception_ptr e) {
    if (!e) return;
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      sh_.problems.add(who + ": escaped: " + x.what());
    }
    sh_.counters.errors.fetch_add(1);
  }

  SimShared& sh_;
  std::vector<std::unique_ptr<net::io_context>> contexts_;
  std::vector<std::unique_ptr<Shard>> shards_;
  std::vector<std::thread> threads_;
  std::atomic<size_t> finished_{0};
};

// Prints the report, writes it to --json; the exit code says whether the run was clean.
int publish(const SimShared& sh, const std::vector<SimUser>& users, const ServerSamples& server,
            const RunTimes& times) {
  const auto report = build_report(sh, users, server, times);
  const std::string text = report.dump(2);
  if (!sh.options.json_path.empty()) {
    std::ofstream out(sh.options.json_path);
    out << text << "\n";
  }
  std::cout << text << std::endl;
  const bool clean = report["connected"].get<uint64_t>() == sh.options.users &&
                     report["errors"].get<uint64_t>() == 0 && report["disconnects"].get<uint64_t>() == 0;
  return clean ? 0 : 3;
}

}  // namespace

int run_load(const SimOptions& options) {
  SimShared sh;
  sh.options = options;
  if (!load_motions(sh)) return 2;
  std::vector<SimUser> users = make_users(sh.options);
  ServerSamples server;
  take_sample(sh.options, server, server.baseline);
  if (!server.baseline) {
    std::fprintf(stderr, "embody-sim: cannot read http://%s:%u/metrics: %s\n", sh.options.url.host.c_str(),
                 sh.options.url.port, server.errors.back().c_str());
    return 1;
  }
  ShardPool pool(sh, sh.options.threads);
  sh.t0 = Clock::now();
  pool.start(users);
  const RunTimes times = SimClock(sh, server).run();
  sh.stopping = true;
  pool.wait_for_users(users.size());
  pool.stop();
  return publish(sh, users, server, times);
}

}  // namespace embody::sim
