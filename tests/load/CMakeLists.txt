# The load benchmark (issue 7): run.sh drives a fresh embody-server with embody-sim (tests/sim,
# added from the top level) at 100 to 2000 users; echo_floor is its floor, a bare Beast echo of
# the server's frame sizes on the same machine.
add_executable(echo_floor echo_floor.cpp)
target_link_libraries(echo_floor PRIVATE embody_os Boost::headers Threads::Threads)
