// The chaos actors: one coroutine per actor on the actors' io_context (one thread). Each keeps
// its own record in the Book (open, room, id, what it saw), counts what it does, and reports
// anything the server did that its kind does not allow as a finding. Each honours the Book's
// phase: at `pausing` it finishes its episode and holds still, at `stopping` it leaves for good.
#pragma once

#include <boost/asio/io_context.hpp>
#include <string>
#include <vector>

#include "chaos_book.hpp"
#include "chaos_options.hpp"
#include "motion.hpp"

namespace embody::sim::chaos {

struct ActorEnv {
  const ChaosOptions& options;
  Book& book;
  std::vector<std::string> avatars;  // catalog ids (/api/avatars), for set_avatar
  const MotionSource& motion;        // the observers' and flooders' poses
};

// Starts every actor of env.book.kinds(); each calls book.set_done when it has ended.
void spawn_actors(boost::asio::io_context& ioc, ActorEnv& env);

}  // namespace embody::sim::chaos
