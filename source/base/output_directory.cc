#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>

#include <filesystem>
#include <fstream>
#include <iterator>

namespace fs = std::filesystem;

namespace myocem
{
  OutputDirectory::OutputDirectory(const std::string &requested, const std::string &prm_file)
    : dir(requested.empty() ? (fs::path("output") / fs::path(prm_file).stem()).string() : requested)
  {}

  std::string OutputDirectory::file(const std::string &name) const
  {
    return (fs::path(dir) / name).string();
  }

  void OutputDirectory::prepare(const bool overwrite) const
  {
    std::error_code ec;
    if (fs::exists(dir, ec))
      {
        if (!fs::is_directory(dir, ec))
          throw InputError("Output directory '" + dir + "' exists and is not a directory");
        const bool holds_run = fs::exists(fs::path(dir) / "used_parameters.prm", ec);
        const bool empty     = fs::is_empty(dir, ec);
        if (!empty && !holds_run)
          throw InputError("Output directory '" + dir +
                           "' is not empty and holds no myocem run; choose another one");
        if (holds_run && !overwrite)
          throw InputError("Output directory '" + dir +
                           "' already holds a run; pass --overwrite to replace it, or choose "
                           "another directory with -o DIR");
        if (holds_run)
          for (const auto &entry : fs::directory_iterator(dir))
            fs::remove_all(entry.path());
      }
    fs::create_directories(dir, ec);
    if (ec)
      throw InputError("Output directory '" + dir + "' cannot be created: " + ec.message());
  }

  void OutputDirectory::discard() const
  {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }

  void OutputDirectory::prepare_restart(const std::string &used_parameters) const
  {
    const std::string used = file("used_parameters.prm");
    std::ifstream     in(used);
    if (!in)
      throw InputError("--restart: '" + dir + "' holds no run to go on with");
    std::string earlier((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (earlier != used_parameters)
      throw InputError("--restart: the parameters differ from those of the run in '" + dir + "' (" + used +
                       "); a restart must use the same input");
    if (!fs::exists(fs::path(dir) / "checkpoint" / "manifest.txt"))
      throw InputError("--restart: '" + dir + "' holds no checkpoint (set `Muscle/Checkpoint interval` > 0)");
    // summary.json is the last file a run writes.
    if (fs::exists(fs::path(dir) / "summary.json"))
      throw InputError("--restart: the run in '" + dir + "' has finished (its summary.json is written); there is "
                       "nothing to go on with");
  }

  void write_file_atomically(const std::string &path, const std::string &content)
  {
    const std::string tmp = path + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary);
      out << content;
      out.close();
      if (!out)
        throw RunError("cannot write '" + tmp + "'");
    }
    fs::rename(tmp, path);
  }
} // namespace myocem
