#include "chaos_run.hpp"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>

#include "chaos_actors.hpp"
#include "chaos_probe.hpp"
#include "chaos_report.hpp"

namespace embody::sim::chaos {

namespace {

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

class Controller {
 public:
  Controller(const ChaosOptions& o, Book& book) : o_(o), book_(book) {}

  // The continuous checks: the process lives, /healthz answers. false: the server is gone.
  bool watch() {
    if (o_.server_pid > 0) {
      checks_.add("process");
      std::string why;
      if (!process_alive(o_.server_pid, why)) {
        book_.finding("server_died", why);
        return false;
      }
    }
    checks_.add("healthz");
    std::string error;
    auto h = http_get(o_.url, "/healthz", 2.0, error);
    const bool ok = h && h->status == 200;
    if (!ok && healthy_)  // once per outage, not once per second
      book_.finding("healthz", h ? "/healthz answered " + std::to_string(h->status) : error);
    healthy_ = ok;
    failures_ = ok ? 0 : failures_ + 1;
    return failures_ < 5;
  }

  // Pauses the actors, lets their closes land, compares, resumes.
  void checkpoint() {
    ++checks_.checkpoints;
    book_.set_phase(Phase::pausing);
    quiesce();
    sleep_s(o_.settle);
    compare_until_settled();
    check_redis(false);
    if (!o_.quiet)
      std::fprintf(stderr, "[chaos] %6.1fs checkpoint %llu: %llu findings so far\n", book_.now_s(),
                   static_cast<unsigned long long>(checks_.checkpoints),
                   static_cast<unsigned long long>(book_.finding_count()));
    book_.set_phase(Phase::running);
  }

  // Everyone leaves; then no users, no rooms, memory near its start, no claims (unless the
  // server is gone: then there is nothing to compare with).
  void finish(bool server_gone) {
    book_.set_phase(Phase::stopping);
    const auto give_up = Clock::now() + std::chrono::seconds(20);
    while (!book_.all_done() && Clock::now() < give_up) sleep_s(0.05);
    if (!book_.all_done()) book_.finding("tool", "actors still running 20 s after the stop: " + join(book_.unsettled()));
    checks_.run_s = book_.now_s();
    if (server_gone) return;
    ++checks_.checkpoints;
    sleep_s(o_.settle);
    compare_until_settled();
    check_memory();
    check_redis(true);
  }

  void read_memory_start() { checks_.memory_start = resident_bytes(); }
  const CheckTally& checks() const { return checks_; }

 private:
  static std::string join(const std::vector<std::string>& v) {
    std::string out;
    for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
    return out;
  }

  double resident_bytes() {
    std::string error;
    auto m = scrape_metrics(o_.url, error);
    return m ? metric(*m, "process_resident_memory_bytes", 0) : 0;
  }

  void quiesce() {
    // Actors finish their episode (bounded by their own timeouts: 5 s waits, at most two).
    const auto give_up = Clock::now() + std::chrono::seconds(20);
    while (!book_.all_quiescent() && Clock::now() < give_up) sleep_s(0.05);
    if (!book_.all_quiescent())
      book_.finding("unsettled", "actors not quiescent 20 s into a checkpoint: " + join(book_.unsettled()));
  }

  void compare_until_settled();
  void check_redis(bool final);
  void check_memory();

  const ChaosOptions& o_;
  Book& book_;
  CheckTally checks_;
  bool healthy_ = true;
  int failures_ = 0;
};

// Polls until the server agrees with the actors or settle_timeout passes; then what still differs
// is a finding. Counts one check per invariant and observer.
void Controller::compare_until_settled() {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.settle_timeout));
  std::vector<Mismatch> last;
  Truth truth;
  for (;;) {
    truth = book_.truth();
    std::string error;
    auto m = scrape_metrics(o_.url, error);
    last = m ? compare_gauges(truth, *m) : std::vector<Mismatch>{{"metrics", "no /metrics: " + error}};
    for (auto& mm : compare_members(truth, 0.5)) last.push_back(std::move(mm));
    if (last.empty() || Clock::now() >= deadline) break;
    sleep_s(0.2);
  }
  checks_.add("metrics", 3);
  checks_.add("members", truth.observers.size());
  checks_.add("peers", truth.observers.size());
  for (const auto& mm : last)
    book_.finding(mm.kind, mm.description + " (after " + std::to_string(o_.settle_timeout).substr(0, 3) + " s of settling)");
}

void Controller::check_redis(bool final) {
  if (!o_.redis) return;
  if (final) {
    // Every room's claim may be judged once 3x the lease has passed since its last use.
    double latest = 0;
    for (const auto& [room, t] : book_.last_touched()) latest = std::max(latest, t);
    const double wait = latest + 3.0 * o_.lease_ms / 1000.0 + 0.6 - book_.now_s();
    if (wait > 0) sleep_s(wait);
  }
  std::string error;
  auto keys = redis_room_keys(*o_.redis, error);
  checks_.add("redis");
  if (!keys) return book_.finding("redis", error);
  for (const auto& mm : stale_claims(*keys, book_.truth(), book_.last_touched(), book_.now_s(), o_.lease_ms))
    book_.finding(mm.kind, mm.description);
}

void Controller::check_memory() {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.settle_timeout));
  std::optional<Mismatch> m;
  do {
    checks_.memory_end = resident_bytes();
    m = compare_memory(checks_.memory_start, checks_.memory_end, o_.memory_slack_mb);
    if (m) sleep_s(0.25);
  } while (m && Clock::now() < deadline);
  checks_.add("memory");
  if (checks_.memory_start <= 0 || checks_.memory_end <= 0) return book_.finding("memory", "process_resident_memory_bytes not read");
  if (m) book_.finding(m->kind, m->description);
}

}  // namespace

int run_chaos(const ChaosOptions& o) {
  std::string error;
  auto catalog = http_get(o.url, "/api/avatars", 5.0, error);
  if (!catalog || catalog->status != 200) {
    std::fprintf(stderr, "embody-sim --chaos: cannot read /api/avatars: %s\n", catalog ? "not 200" : error.c_str());
    return 1;
  }
  std::string motion_error;
  auto motion = make_motion("synthetic", motion_error);
  Book book(assign_kinds(o.users, o.only), o.url.text());
  ActorEnv env{o, book, avatar_ids(catalog->body), *motion};
  Controller control(o, book);
  control.read_memory_start();

  boost::asio::io_context ioc(1);
  auto work = boost::asio::make_work_guard(ioc);
  spawn_actors(ioc, env);
  std::thread actors([&] { ioc.run(); });
  double next_checkpoint = o.checkpoint_every;
  bool server_gone = false;
  while (book.now_s() < o.seconds) {
    sleep_s(std::min(1.0, o.seconds - book.now_s()));
    if ((server_gone = !control.watch())) break;  // nothing more to learn
    // A checkpoint unless the run's end (a checkpoint of its own) is near.
    if (book.now_s() >= next_checkpoint && o.seconds - book.now_s() > 2.0) {
      control.checkpoint();
      next_checkpoint = book.now_s() + o.checkpoint_every;
    }
  }
  control.finish(server_gone);
  work.reset();
  ioc.stop();
  actors.join();

  const auto report = build_chaos_report(o, book, control.checks());
  if (!o.json_path.empty()) std::ofstream(o.json_path) << report.dump(2) << "\n";
  std::cout << report.dump(2) << std::endl;
  std::fputs(chaos_summary(report).c_str(), stderr);
  return book.finding_count() == 0 ? 0 : 1;
}

int chaos_main(const std::vector<std::string>& args) {
  auto parsed = parse_chaos_options(args);
  if (!parsed.options) {
    std::fputs(parsed.message.c_str(), parsed.exit_code ? stderr : stdout);
    return parsed.exit_code;
  }
  return run_chaos(*parsed.options);
}

}  // namespace embody::sim::chaos
