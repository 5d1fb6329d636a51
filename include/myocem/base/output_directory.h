#ifndef MYOCEM_BASE_OUTPUT_DIRECTORY_H
#define MYOCEM_BASE_OUTPUT_DIRECTORY_H

#include <string>

namespace myocem
{
  /**
   * The directory that receives every file of a run.
   *
   * It is prepared only once all input has been validated. A directory that
   * already holds a run (it has a used_parameters.prm) is refused unless
   * overwriting was asked for; then the files of the old run are removed so
   * that stale VTU/PVD files cannot mislead ParaView. A non-empty directory
   * that holds no run is never cleared.
   */
  class OutputDirectory
  {
  public:
    /// @p requested: value of "Output directory" (empty: default), @p prm_file:
    /// the parameter file, whose stem names the default output/<stem>.
    OutputDirectory(const std::string &requested, const std::string &prm_file);

    const std::string &path() const { return dir; }

    /// Path of @p name inside the directory.
    std::string file(const std::string &name) const;

    /// Creates (or clears, with @p overwrite) the directory; throws
    /// InputError if it holds a run and @p overwrite is false. Call on one
    /// MPI rank only.
    void prepare(bool overwrite) const;

    /// For --restart: the directory must hold a run of the same parameters
    /// (@p used_parameters, as written to used_parameters.prm) with a
    /// checkpoint; nothing is removed. Throws InputError otherwise.
    void prepare_restart(const std::string &used_parameters) const;

    /// Removes the directory that prepare() made, with what the run wrote
    /// into it: for input refused after the run began (e.g. a mesh with
    /// fewer cells than MPI ranks), which leaves no half-written output.
    /// The directory holds nothing else: prepare() refuses one that holds
    /// files other than a run's. Call on one MPI rank only.
    void discard() const;

  private:
    std::string dir;
  };

  /// Writes @p content to @p path atomically (temporary file, then rename),
  /// so that an interrupted run never leaves a half-written file.
  void write_file_atomically(const std::string &path, const std::string &content);
} // namespace myocem

#endif
