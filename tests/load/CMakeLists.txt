# The load benchmark's floor (issue 7): a bare Beast echo of the server's frame sizes.
add_executable(echo_floor echo_floor.cpp)
target_link_libraries(echo_floor PRIVATE embody_common Boost::headers Threads::Threads)
