# lps::protocol: byte-fed sentence parser, SHA-256, the maintenance protocol and its file store.
add_library(lps_protocol STATIC sentence_parser.cpp sha256.cpp file_store.cpp maintenance.cpp
            binary_frame.cpp)
target_include_directories(lps_protocol PUBLIC ${PROJECT_SOURCE_DIR}/firmware/src)
target_link_libraries(lps_protocol PRIVATE lps_nmea lps_warnings)
