#ifndef MYOCEM_BASE_MEMORY_BYTES_H
#define MYOCEM_BASE_MEMORY_BYTES_H

#include <cstddef>
#include <type_traits>
#include <vector>

namespace myocem
{
  namespace internal
  {
    template <typename T>
    struct IsVector : std::false_type
    {};
    template <typename T, typename A>
    struct IsVector<std::vector<T, A>> : std::true_type
    {};
  } // namespace internal

  /// Bytes a vector holds: itself and its allocated elements, nested
  /// vectors included (for the memory counts that runs report).
  template <typename T>
  std::size_t bytes_of(const std::vector<T> &v)
  {
    std::size_t bytes = sizeof(v) + sizeof(T) * v.capacity();
    if constexpr (internal::IsVector<T>::value)
      for (const auto &e : v)
        bytes += bytes_of(e) - sizeof(e);
    return bytes;
  }
} // namespace myocem

#endif
