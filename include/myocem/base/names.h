#ifndef MYOCEM_BASE_NAMES_H
#define MYOCEM_BASE_NAMES_H

#include <string>
#include <vector>

namespace myocem
{
  /// The keys of a name-keyed registry (a std::map), in its (sorted) order.
  template <typename Map>
  std::vector<std::string> keys_of(const Map &map)
  {
    std::vector<std::string> keys;
    keys.reserve(map.size());
    for (const auto &entry : map)
      keys.push_back(entry.first);
    return keys;
  }

  /// "a|b|c": names joined as a deal.II Patterns::Selection wants them.
  inline std::string selection_pattern(const std::vector<std::string> &names)
  {
    std::string pattern;
    for (const auto &name : names)
      pattern += (pattern.empty() ? "" : "|") + name;
    return pattern;
  }
} // namespace myocem

#endif
