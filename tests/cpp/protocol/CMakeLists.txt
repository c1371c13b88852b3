# Tests of lps::protocol: the sentence parser against bad input, SHA-256 (FIPS 180-4), CRC-32 and
# base64, the atomic file store, and the maintenance protocol replayed from
# tests/vectors/protocol_frames.json.
lps_add_test(test_protocol
  SOURCES sentence_parser_test.cpp sha256_test.cpp file_store_test.cpp maintenance_test.cpp
          binary_frame_test.cpp
  LIBS lps_protocol nlohmann_json::nlohmann_json)
