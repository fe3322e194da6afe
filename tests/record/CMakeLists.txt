find_package(ZLIB REQUIRED)

sextant_add_test(record mcap_writer_test
  SOURCES mcap_writer_test.cc
  DEPS sextant::record sextant_testing ZLIB::ZLIB)
