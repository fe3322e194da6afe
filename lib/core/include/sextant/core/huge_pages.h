// Transparent huge pages for large buffers filled once (a map file, its sections). On a VM a
// first touch of a 4 KiB page can cost several microseconds (8 us measured on the machine of
// 2026-12-23), so a 240 MiB map paid about a second in page faults; 2 MiB pages make that
// 512 times fewer. Debian's default THP mode ("madvise") gives them only when asked.
#pragma once

#include <cstddef>
#include <vector>

namespace sextant {

// Asks for huge pages over the 2 MiB-aligned part of [data, data + bytes), before it is first
// touched. Below 4 MiB, or where the kernel refuses, it does nothing: only speed is at stake.
void AdviseHugePages(void* data, std::size_t bytes) noexcept;

// v->resize(n) (value-initialised), its storage advised first.
template <typename T>
void ResizeWithHugePages(std::vector<T>* v, std::size_t n) {
  v->reserve(n);
  AdviseHugePages(v->data(), n * sizeof(T));
  v->resize(n);
}

}  // namespace sextant
