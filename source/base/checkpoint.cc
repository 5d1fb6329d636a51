#include <myocem/base/checkpoint.h>
#include <myocem/base/input_error.h>
#include <myocem/base/output_directory.h>

#include <deal.II/base/mpi.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace myocem
{
  namespace
  {
    std::string rank_file(const fs::path &dir, const unsigned rank, const unsigned long step)
    {
      return (dir / ("rank-" + std::to_string(rank) + ".step-" + std::to_string(step) + ".bin")).string();
    }

    volatile std::sig_atomic_t termination_signal = 0;

    extern "C" void on_termination(int signal) { termination_signal = signal; }

    /// A test hook: with MYOCEM_TEST_KILL_IN_CHECKPOINT=N in the
    /// environment, the process kills itself (SIGKILL) in the middle of
    /// writing its N-th checkpoint, after every rank's file is written and
    /// before the manifest names them, the moment at which a checkpoint is
    /// most exposed; tests/checkpoint/fiber_restart_test.sh restarts from
    /// what it leaves.
    void maybe_die_while_writing()
    {
      static const char   *kill_at = std::getenv("MYOCEM_TEST_KILL_IN_CHECKPOINT");
      static unsigned long written = 0;
      if (kill_at && ++written == std::strtoul(kill_at, nullptr, 10))
        std::raise(SIGKILL);
    }

    unsigned long read_checkpoint_step(const fs::path &dir)
    {
      std::ifstream in(dir / "manifest.txt");
      std::string   line;
      while (std::getline(in, line))
        if (line.rfind("step = ", 0) == 0)
          return std::stoul(line.substr(7));
      return 0;
    }
  } // namespace

  void write_checkpoint(const std::string &output_directory, const Checkpoint &checkpoint, const MPI_Comm comm)
  {
    const fs::path dir   = fs::path(output_directory) / "checkpoint";
    const unsigned rank  = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    if (rank == 0)
      fs::create_directories(dir);
    MPI_Barrier(comm);
    write_file_atomically(rank_file(dir, rank, checkpoint.step), checkpoint.rank_data);
    MPI_Barrier(comm); // every rank's file is complete before the manifest names it
    maybe_die_while_writing();
    std::string previous;
    if (rank == 0)
      {
        if (fs::exists(dir / "manifest.txt"))
          previous = std::to_string(read_checkpoint_step(dir));
        std::ostringstream manifest;
        manifest << "step = " << checkpoint.step << "\nranks = " << ranks << '\n';
        for (const auto &[key, value] : checkpoint.manifest)
          manifest << key << " = " << value << '\n';
        write_file_atomically((dir / "manifest.txt").string(), manifest.str());
      }
    previous = dealii::Utilities::MPI::broadcast(comm, previous, 0);
    if (!previous.empty() && std::stoul(previous) != checkpoint.step)
      fs::remove(rank_file(dir, rank, std::stoul(previous)));
  }

  bool has_checkpoint(const std::string &output_directory)
  {
    return fs::exists(fs::path(output_directory) / "checkpoint" / "manifest.txt");
  }

  Checkpoint read_checkpoint(const std::string &output_directory, const MPI_Comm comm)
  {
    const fs::path    dir      = fs::path(output_directory) / "checkpoint";
    const std::string manifest = (dir / "manifest.txt").string();
    std::ifstream     in(manifest);
    if (!in)
      throw InputError(manifest + ": no checkpoint to restart from");
    Checkpoint  checkpoint;
    std::string line;
    unsigned    number = 0;
    while (std::getline(in, line))
      {
        ++number;
        const auto eq = line.find(" = ");
        if (eq == std::string::npos)
          throw InputError(manifest + ":" + std::to_string(number) + ": not a `key = value` line");
        checkpoint.manifest[line.substr(0, eq)] = line.substr(eq + 3);
      }
    if (!checkpoint.manifest.count("step") || !checkpoint.manifest.count("ranks"))
      throw InputError(manifest + ": has no step or ranks");
    checkpoint.step      = std::stoul(checkpoint.manifest["step"]);
    const unsigned ranks = std::stoul(checkpoint.manifest["ranks"]);
    if (ranks != dealii::Utilities::MPI::n_mpi_processes(comm))
      throw InputError(manifest + ": written by " + std::to_string(ranks) +
                       " MPI ranks; a restart needs the same number (mpirun -np " + std::to_string(ranks) + ")");
    const std::string file = rank_file(dir, dealii::Utilities::MPI::this_mpi_process(comm), checkpoint.step);
    std::ifstream     data(file, std::ios::binary);
    if (!data)
      throw InputError(file + ": missing; the checkpoint is incomplete");
    std::ostringstream bytes;
    bytes << data.rdbuf();
    checkpoint.rank_data = bytes.str();
    return checkpoint;
  }

  void install_termination_handler()
  {
    std::signal(SIGTERM, on_termination);
    std::signal(SIGINT, on_termination);
  }

  bool termination_requested(const MPI_Comm comm)
  {
    return dealii::Utilities::MPI::max(int(termination_signal != 0), comm) != 0;
  }

  void BinaryReader::check(const std::size_t n) const
  {
    if (position + n > data.size())
      throw InputError("checkpoint data end early: written by another version of myocem?");
  }

  std::string exact_numbers(const std::vector<double> &values)
  {
    std::string text;
    char        buffer[40];
    for (const double v : values)
      {
        std::snprintf(buffer, sizeof(buffer), "%a", v);
        text += (text.empty() ? "" : " ") + std::string(buffer);
      }
    return text;
  }

  std::vector<double> parse_exact_numbers(const std::string &text)
  {
    std::vector<double> values;
    std::istringstream  in(text);
    std::string         word;
    while (in >> word)
      values.push_back(std::strtod(word.c_str(), nullptr));
    return values;
  }

  /// Pairs (a, b) as exact numbers "a b a b ...", and back.
  std::string exact_pairs(const std::vector<std::pair<double, double>> &pairs)
  {
    std::vector<double> values;
    for (const auto &[a, b] : pairs)
      values.insert(values.end(), {a, b});
    return exact_numbers(values);
  }

  std::vector<std::pair<double, double>> parse_exact_pairs(const std::string &text)
  {
    const auto                             values = parse_exact_numbers(text);
    std::vector<std::pair<double, double>> pairs;
    for (std::size_t i = 0; i + 1 < values.size(); i += 2)
      pairs.emplace_back(values[i], values[i + 1]);
    return pairs;
  }

  std::string series_entries(const std::vector<std::pair<double, std::string>> &entries)
  {
    std::string text;
    for (const auto &[t, file] : entries)
      text += (text.empty() ? "" : " ") + exact_numbers({t}) + " " + file;
    return text;
  }

  std::vector<std::pair<double, std::string>> parse_series_entries(const std::string &text)
  {
    std::vector<std::pair<double, std::string>> entries;
    std::istringstream                          in(text);
    std::string                                 t, file;
    while (in >> t >> file)
      entries.emplace_back(std::strtod(t.c_str(), nullptr), file);
    return entries;
  }
} // namespace myocem
