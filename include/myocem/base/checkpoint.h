#ifndef MYOCEM_BASE_CHECKPOINT_H
#define MYOCEM_BASE_CHECKPOINT_H

#include <mpi.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace myocem
{
  /**
   * Checkpoints in `OUTPUT/checkpoint/`: one binary file per MPI rank,
   * `rank-R.step-K.bin`, and `manifest.txt` (the step K, the rank count and
   * the study's own `key = value` lines). Each file is written under a
   * temporary name and renamed; the manifest is renamed last, after all
   * ranks have their files, and only then are the files of the previous
   * checkpoint removed. A run killed at any moment, also while writing,
   * leaves the manifest naming a complete checkpoint.
   */
  struct Checkpoint
  {
    unsigned long                      step = 0;
    std::map<std::string, std::string> manifest;
    std::string                        rank_data; ///< this rank's binary data
  };

  /// Writes a checkpoint collectively; @p manifest is taken from rank 0.
  void write_checkpoint(const std::string &output_directory, const Checkpoint &checkpoint, MPI_Comm comm);

  /// Reads the latest checkpoint collectively. Throws InputError if there is
  /// none, or if it was written with another number of ranks.
  Checkpoint read_checkpoint(const std::string &output_directory, MPI_Comm comm);

  /// Whether @p output_directory holds a checkpoint (its manifest).
  bool has_checkpoint(const std::string &output_directory);

  /// SIGTERM and SIGINT then only set a flag, which the run polls between
  /// steps to write a checkpoint and stop cleanly.
  void install_termination_handler();

  /// Whether a termination signal reached any rank. Collective.
  bool termination_requested(MPI_Comm comm);

  /// Doubles as hex floats, exactly ("0x1.8p+1 0x1p-3 ..."), for a
  /// manifest's lines, and back.
  std::string         exact_numbers(const std::vector<double> &values);
  std::vector<double> parse_exact_numbers(const std::string &text);
  /// Pairs (a, b) as exact numbers "a b a b ...", and back.
  std::string                            exact_pairs(const std::vector<std::pair<double, double>> &pairs);
  std::vector<std::pair<double, double>> parse_exact_pairs(const std::string &text);
  /// The entries (time, file) of a .pvd series, and back.
  std::string series_entries(const std::vector<std::pair<double, std::string>> &entries);
  std::vector<std::pair<double, std::string>> parse_series_entries(const std::string &text);

  /// Binary packing of numbers and vectors of numbers for rank_data.
  class BinaryWriter
  {
  public:
    template <typename T>
    void put(const T &value)
    {
      data.append(reinterpret_cast<const char *>(&value), sizeof(T));
    }
    template <typename Vector>
    void put_vector(const Vector &v)
    {
      put<unsigned long>(v.size());
      for (const auto x : v)
        put<double>(x);
    }
    std::string data;
  };

  class BinaryReader
  {
  public:
    explicit BinaryReader(const std::string &d)
      : data(d)
    {}
    template <typename T>
    T get()
    {
      check(sizeof(T));
      T value;
      data.copy(reinterpret_cast<char *>(&value), sizeof(T), position);
      position += sizeof(T);
      return value;
    }
    template <typename Vector>
    Vector get_vector()
    {
      Vector v(get<unsigned long>());
      for (auto &x : v)
        x = get<double>();
      return v;
    }
    bool at_end() const { return position == data.size(); }

  private:
    void              check(std::size_t n) const;
    const std::string &data;
    std::size_t        position = 0;
  };
} // namespace myocem

#endif
