#include <myocem/base/input_error.h>
#include <myocem/base/names.h>
#include <myocem/studies/study.h>

#include <map>

namespace myocem::studies
{
  namespace
  {
    // Function-local static: safe to use from other translation units'
    // static initializers (the self-registration of studies).
    std::map<std::string, StudyInfo> &registry()
    {
      static std::map<std::string, StudyInfo> studies;
      return studies;
    }
  } // namespace

  bool register_study(const StudyInfo &info)
  {
    registry()[info.name] = info;
    return true;
  }

  const StudyInfo &find_study(const std::string &name)
  {
    const auto it = registry().find(name);
    if (it == registry().end())
      throw InputError("unknown study type '" + name + "'; known: " + study_names_pattern());
    return it->second;
  }

  std::vector<std::string> study_names()
  {
    return keys_of(registry());
  }

  std::string study_names_pattern()
  {
    return selection_pattern(study_names());
  }
} // namespace myocem::studies
