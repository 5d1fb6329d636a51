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

  /// Bytes a vector holds: itself and its elements, nested vectors
  /// included (for the memory counts that runs report). Counted by size,
  /// not capacity, so that a run restarted from a checkpoint (whose
  /// vectors are allocated anew) reports what the uninterrupted one does.
  template <typename T>
  std::size_t bytes_of(const std::vector<T> &v)
  {
    std::size_t bytes = sizeof(v) + sizeof(T) * v.size();
    if constexpr (internal::IsVector<T>::value)
      for (const auto &e : v)
        bytes += bytes_of(e) - sizeof(e);
    return bytes;
  }
} // namespace myocem

#endif
