// Hand-made image files for the tests of bad input.
#pragma once

#include <cstdint>
#include <vector>

namespace sextant::testing {

// A small PNG whose header claims width x height (a decompression bomb's first bytes: a file of
// a few dozen bytes that asks for gigabytes). Its pixel data is not there; a decoder that reads
// past the header finds it corrupt.
inline std::vector<std::uint8_t> PngClaimingSize(std::uint32_t width, std::uint32_t height) {
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  auto put32 = [](std::vector<std::uint8_t>* out, std::uint32_t value) {
    for (int shift = 24; shift >= 0; shift -= 8) out->push_back((value >> shift) & 0xFF);
  };
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    put32(&png, static_cast<std::uint32_t>(data.size()));
    std::vector<std::uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    std::uint32_t crc = 0xFFFFFFFFu;  // the PNG CRC-32 (ISO 3309), bit by bit
    for (std::uint8_t byte : body) {
      crc ^= byte;
      for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    png.insert(png.end(), body.begin(), body.end());
    put32(&png, crc ^ 0xFFFFFFFFu);
  };
  std::vector<std::uint8_t> header;
  put32(&header, width);
  put32(&header, height);
  header.insert(header.end(), {8, 0, 0, 0, 0});  // 8-bit grey, deflate, no filter, no interlace
  chunk("IHDR", header);
  chunk("IDAT", {0x78, 0x9C, 0x01, 0x00});  // a deflate stream cut short
  chunk("IEND", {});
  return png;
}

}  // namespace sextant::testing
