# lps::serial: the tractor link — a termios serial port, a pseudo-terminal, stdout or a file.
add_library(lps_serial STATIC serial_link.cpp)
target_include_directories(lps_serial PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_serial PRIVATE lps_warnings)
