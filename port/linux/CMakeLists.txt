# ridgeline_port_linux: the Linux port layer, thin adapters behind the small interfaces of
# include/ridgeline/port/*.hpp (frame source, trigger, lines, byte streams). C++17, may allocate
# at setup, never per frame. Errors: setup calls (open, connect) return io::outcome (io/: a status
# code and a message, the host's one error shape), per-frame calls a bare status (no allocation)
# with the message in last_error(). Every descriptor an adapter owns is a
# port::unique_fd (unique_fd.hpp); every received byte stream is decoded by one model,
# port::frame_receiver / port::framed_stream (frame_receiver.hpp, header-only).
#
# Sources: src/*.cpp (UART, TCP, V4L2, ...). GPIO (libgpiod 1.6 or 2.x, chosen at configure
# time) is added by gpio.cmake.
file(GLOB RIDGELINE_PORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ridgeline_port_linux STATIC ${RIDGELINE_PORT_SOURCES})
add_library(ridgeline::port_linux ALIAS ridgeline_port_linux)
target_include_directories(ridgeline_port_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ridgeline_port_linux PUBLIC ridgeline::ridgeline ridgeline::io)
target_compile_options(ridgeline_port_linux PRIVATE -Wall -Wextra -Wpedantic -Werror)
find_package(Threads REQUIRED)
target_link_libraries(ridgeline_port_linux PUBLIC Threads::Threads)

include(${CMAKE_CURRENT_SOURCE_DIR}/gpio.cmake OPTIONAL)
