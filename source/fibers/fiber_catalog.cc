#include <myocem/fibers/fiber_catalog.h>

#include <myocem/base/input_error.h>
#include <myocem/base/memory_bytes.h>

#include <deal.II/base/mpi.h>
#include <deal.II/boost_adaptors/bounding_box.h>
#include <deal.II/numerics/rtree.h>

#include <boost/geometry/index/rtree.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

namespace myocem::fibers
{
  namespace
  {
    dealii::Point<3> point(const Point &p) { return dealii::Point<3>(p[0], p[1], p[2]); }

    /// Whether the bounding box of segment a-b meets @p box (closed).
    bool segment_meets(const Point &a, const Point &b, const dealii::BoundingBox<3> &box)
    {
      const auto &[lo, hi] = box.get_boundary_points();
      for (unsigned d = 0; d < 3; ++d)
        if (std::max(a[d], b[d]) < lo[d] || std::min(a[d], b[d]) > hi[d])
          return false;
      return true;
    }

    /// Maximal runs of consecutive segments (sorted, unique) as pieces.
    void add_runs(const Fiber &fiber, const std::size_t f, const std::size_t first_global,
                  const std::vector<std::size_t> &segments, std::vector<FiberPiece> &out)
    {
      for (std::size_t s = 0; s < segments.size();)
        {
          std::size_t e = s;
          while (e + 1 < segments.size() && segments[e + 1] == segments[e] + 1)
            ++e;
          FiberPiece piece;
          piece.fiber        = f;
          piece.first        = segments[s];
          piece.first_global = first_global + segments[s];
          piece.nodes.assign(fiber.nodes.begin() + segments[s], fiber.nodes.begin() + segments[e] + 2);
          out.push_back(std::move(piece));
          s = e + 1;
        }
    }

    /// A box around a run of segments of a fiber: (fiber, first segment).
    using RunEntry = std::pair<dealii::BoundingBox<3>, std::pair<unsigned, unsigned>>;

    /// The boxes around the runs of @p run_length segments of fiber @p f,
    /// appended to @p entries.
    void add_run_boxes(const std::vector<Point> &nodes, const unsigned f, const std::size_t run_length,
                       std::vector<RunEntry> &entries)
    {
      for (std::size_t s = 0; s + 1 < nodes.size(); s += run_length)
        entries.emplace_back(bounding_box_of(nodes, s, std::min(nodes.size() - 1, s + run_length)),
                             std::make_pair(f, unsigned(s)));
    }

    /// The pieces of the fibers whose runs of @p run_length segments in
    /// @p tree meet @p region: the runs grouped by fiber, each fiber taken
    /// once from @p fiber_of (a reference valid until its next call), its
    /// segments in those runs that meet @p region cut into maximal runs.
    template <typename FirstOf, typename FiberOf>
    std::vector<FiberPiece> pieces_in_runs(const dealii::RTree<RunEntry> &tree, const std::size_t run_length,
                                           const FirstOf &first_of, const dealii::BoundingBox<3> &region,
                                           const FiberOf &fiber_of)
    {
      std::map<std::size_t, std::vector<std::size_t>> runs; // first segments of the runs that meet it, per fiber
      for (auto it = tree.qbegin(boost::geometry::index::intersects(region)); it != tree.qend(); ++it)
        runs[it->second.first].push_back(it->second.second);
      std::vector<FiberPiece> out;
      for (const auto &[f, starts] : runs)
        {
          const Fiber             &fiber = fiber_of(f);
          std::vector<std::size_t> segments;
          for (const std::size_t s0 : starts)
            for (std::size_t s = s0; s < std::min(fiber.nodes.size() - 1, s0 + run_length); ++s)
              if (segment_meets(fiber.nodes[s], fiber.nodes[s + 1], region))
                segments.push_back(s);
          std::sort(segments.begin(), segments.end());
          add_runs(fiber, f, first_of(f), segments, out);
        }
      return out;
    }

    /// The fiber that holds global node @p node, from the first node numbers.
    std::size_t fiber_holding(const std::vector<std::size_t> &first, const std::size_t node)
    {
      return std::size_t(std::upper_bound(first.begin(), first.end(), node) - first.begin()) - 1;
    }

    /// Fibers of total length @p length filling @p box lie some
    /// sqrt(V / L) apart (1 where that is undefined).
    double spacing_of(const dealii::BoundingBox<3> &box, const double length)
    {
      const auto &[lo, hi] = box.get_boundary_points();
      double      volume   = 1;
      for (unsigned d = 0; d < 3; ++d)
        volume *= std::max(hi[d] - lo[d], 1e-3 * lo.distance(hi));
      return length > 0 && volume > 0 ? std::sqrt(volume / length) : 1.0;
    }

    /// A fiber's length as a whole number of 2^-30 cm: their sum is exact,
    /// whatever the order or the ranks that add them up.
    unsigned long long length_units(const double length_cm)
    {
      return static_cast<unsigned long long>(std::llround(std::ldexp(length_cm, 30)));
    }

    /// @p x merged into @p box (the box of @p x alone while @p any is false).
    void merge(dealii::BoundingBox<3> &box, bool &any, const Point &x)
    {
      const dealii::BoundingBox<3> p(std::make_pair(point(x), point(x)));
      if (any)
        box.merge_with(p);
      else
        box = p;
      any = true;
    }
  } // namespace

  // ------------------------------------------------------------------ any

  void FiberCatalog::localize(const std::vector<dealii::BoundingBox<3>> &, const std::vector<std::size_t> &,
                              MPI_Comm) const
  {}

  bool FiberCatalog::beyond_regions() const { return false; }

  unsigned block_rank_of(const std::size_t f, const std::size_t n, const unsigned n_ranks)
  {
    // A guess from the proportion, then corrected by the blocks' own bounds.
    unsigned r = unsigned(std::min<std::size_t>(n_ranks - 1, f * n_ranks / std::max<std::size_t>(n, 1)));
    while (r + 1 < n_ranks && n * (r + 1) / n_ranks <= f)
      ++r;
    while (r > 0 && n * r / n_ranks > f)
      --r;
    return r;
  }

  std::vector<dealii::BoundingBox<3>> owned_region(const dealii::Triangulation<3> &mesh, const double margin)
  {
    bool                   any = false;
    dealii::BoundingBox<3> box;
    for (const auto &cell : mesh.active_cell_iterators())
      if (cell->is_locally_owned())
        {
          if (any)
            box.merge_with(cell->bounding_box());
          else
            box = cell->bounding_box();
          any = true;
        }
    if (!any)
      return {};
    box.extend(margin);
    return {box};
  }

  // ------------------------------------------------------------------ box

  BoxFiberCatalog::BoxFiberCatalog(const BoxFibers &b)
    : box(b)
    , elements(static_cast<unsigned>(std::ceil(b.length / b.n_compartments / b.ds - 1e-9)))
  {}

  std::size_t BoxFiberCatalog::n_fibers() const { return std::size_t(box.n_y) * box.n_z * box.n_compartments; }
  std::size_t BoxFiberCatalog::n_nodes() const { return n_fibers() * (elements + 1); }
  std::size_t BoxFiberCatalog::n_nodes(std::size_t) const { return elements + 1; }
  std::size_t BoxFiberCatalog::first_node(const std::size_t f) const { return f * (elements + 1); }
  std::size_t BoxFiberCatalog::fiber_of_node(const std::size_t node) const { return node / (elements + 1); }

  Point BoxFiberCatalog::node(const unsigned c, const unsigned j, const unsigned k, const unsigned i) const
  {
    const double piece = box.length / box.n_compartments;
    return {{c * piece + piece * i / elements, (j + 0.5) * box.width / box.n_y, (k + 0.5) * box.height / box.n_z}};
  }

  Fiber BoxFiberCatalog::fiber(const std::size_t f) const
  {
    const unsigned j = f % box.n_y, k = (f / box.n_y) % box.n_z, c = f / (std::size_t(box.n_y) * box.n_z);
    Fiber          fiber;
    for (unsigned i = 0; i <= elements; ++i)
      fiber.nodes.push_back(node(c, j, k, i));
    const double   piece = box.length / box.n_compartments;
    fiber.nmj         = box.nmj_fraction * piece;
    fiber.type        = box.type;
    fiber.compartment = c;
    return fiber;
  }

  std::vector<FiberPiece> BoxFiberCatalog::pieces(const dealii::BoundingBox<3> &region) const
  {
    const auto &[lo, hi] = region.get_boundary_points();
    const double piece   = box.length / box.n_compartments;
    // The candidates of a regular grid from a division, each then tested
    // with the very coordinates that fiber() computes.
    const auto range = [](const double a, const double b, const double h, const unsigned n) {
      const long first = std::max(0L, long(std::floor(a / h)) - 1), last = std::min(long(n) - 1, long(std::floor(b / h)) + 1);
      return std::make_pair(first, last);
    };
    std::vector<FiberPiece> out;
    const auto [c0, c1] = range(lo[0], hi[0], piece, box.n_compartments);
    const auto [k0, k1] = range(lo[2], hi[2], box.height / box.n_z, box.n_z);
    const auto [j0, j1] = range(lo[1], hi[1], box.width / box.n_y, box.n_y);
    for (long c = c0; c <= c1; ++c)
      for (long k = k0; k <= k1; ++k)
        for (long j = j0; j <= j1; ++j)
          {
            const auto at = [&](const long i) { return node(c, j, k, i); };
            const auto x  = [&](const long i) { return at(i)[0]; };
            if (at(0)[1] < lo[1] || at(0)[1] > hi[1] || at(0)[2] < lo[2] || at(0)[2] > hi[2])
              continue;
            // Segment i runs from x(i) to x(i + 1): those meeting [lo, hi].
            long first = std::max(0L, long(std::floor((lo[0] - c * piece) / piece * elements)) - 1);
            while (first < long(elements) && x(first + 1) < lo[0])
              ++first;
            long last = std::min(long(elements) - 1, long(std::floor((hi[0] - c * piece) / piece * elements)) + 1);
            while (last >= 0 && x(last) > hi[0])
              --last;
            if (first > last)
              continue;
            const std::size_t f = (std::size_t(c) * box.n_z + k) * box.n_y + j;
            FiberPiece        p;
            p.fiber        = f;
            p.first        = first;
            p.first_global = first_node(f) + first;
            for (long i = first; i <= last + 1; ++i)
              p.nodes.push_back(at(i));
            out.push_back(std::move(p));
          }
    return out; // c, k, j ascending: by fiber number
  }

  dealii::BoundingBox<3> BoxFiberCatalog::bounding_box() const
  {
    return dealii::BoundingBox<3>(std::make_pair(dealii::Point<3>(0, 0.5 * box.width / box.n_y, 0.5 * box.height / box.n_z),
                                                 dealii::Point<3>(box.length, (box.n_y - 0.5) * box.width / box.n_y,
                                                                  (box.n_z - 0.5) * box.height / box.n_z)));
  }

  double BoxFiberCatalog::spacing() const { return std::max(box.width / box.n_y, box.height / box.n_z); }

  std::size_t BoxFiberCatalog::memory_consumption() const { return sizeof(*this); }

  // ----------------------------------------------------------------- list

  struct ListFiberCatalog::Runs
  {
    static constexpr std::size_t segments_per_run = 16;
    using Entry = RunEntry;
    dealii::RTree<Entry> tree;
    std::size_t          n_entries = 0;
  };

  ListFiberCatalog::ListFiberCatalog(std::vector<Fiber> fibers)
    : all(std::move(fibers))
    , runs(std::make_unique<Runs>())
  {
    first.push_back(0);
    std::vector<Runs::Entry> entries;
    for (unsigned f = 0; f < all.size(); ++f)
      {
        const auto &nodes = all[f].nodes;
        first.push_back(first.back() + nodes.size());
        add_run_boxes(nodes, f, Runs::segments_per_run, entries);
      }
    runs->n_entries = entries.size();
    runs->tree      = dealii::pack_rtree(entries);
    bool any        = false;
    for (const auto &f : all)
      for (const auto &x : f.nodes)
        merge(box, any, x);
    unsigned long long length = 0;
    for (const auto &f : all)
      length += length_units(f.arc_lengths().back());
    typical_spacing = spacing_of(box, std::ldexp(double(length), -30));
  }

  ListFiberCatalog::~ListFiberCatalog() = default;

  std::size_t ListFiberCatalog::n_fibers() const { return all.size(); }
  std::size_t ListFiberCatalog::n_nodes() const { return first.back(); }
  std::size_t ListFiberCatalog::n_nodes(const std::size_t f) const { return all[f].nodes.size(); }
  std::size_t ListFiberCatalog::first_node(const std::size_t f) const { return first[f]; }
  std::size_t ListFiberCatalog::fiber_of_node(const std::size_t node) const { return fiber_holding(first, node); }
  Fiber ListFiberCatalog::fiber(const std::size_t f) const { return all[f]; }

  std::vector<FiberPiece> ListFiberCatalog::pieces(const dealii::BoundingBox<3> &region) const
  {
    return pieces_in_runs(
      runs->tree, Runs::segments_per_run, [this](const std::size_t f) { return first[f]; }, region,
      [this](const std::size_t f) -> const Fiber & { return all[f]; });
  }

  dealii::BoundingBox<3> ListFiberCatalog::bounding_box() const { return box; }

  double ListFiberCatalog::spacing() const { return typical_spacing; }

  std::size_t ListFiberCatalog::memory_consumption() const
  {
    std::size_t bytes = sizeof(*this) + bytes_of(first) + sizeof(Runs) +
                        runs->n_entries * sizeof(Runs::Entry);
    for (const auto &f : all)
      bytes += sizeof(f) + bytes_of(f.nodes);
    return bytes;
  }

  // ------------------------------------------------------------ remade

  struct RemadeFiberCatalog::Index
  {
    /// Runs this long get a box of their own in the tree: a box per 128
    /// nodes, where the nodes themselves take 24 B each.
    static constexpr std::size_t segments_per_run = 128;
    /// Bytes of fiber nodes kept after they were made: the fibers near a
    /// rank's subdomain, which its cells and cubes ask for again and again,
    /// up to a bound that does not depend on the muscle (the oldest go
    /// first).
    static constexpr std::size_t cache_bytes = std::size_t(64) << 20;
    using Entry = RunEntry;
    /// A fiber this rank knows.
    struct Known
    {
      std::size_t fiber;
      long long   key;
      std::size_t first; ///< global number of its node 0
      std::size_t n;     ///< nodes
    };
    std::vector<Known>                  known; ///< by fiber number (and so by first node)
    dealii::RTree<Entry>                tree;  ///< the boxes of their runs
    std::size_t                         n_entries = 0;
    std::vector<dealii::BoundingBox<3>> regions; ///< of the last localize()
    bool                                beyond = false;
    std::map<std::size_t, Fiber>        cache;
    std::deque<std::size_t>             cache_order; ///< oldest first
    std::size_t                         cached_bytes = 0;

    /// Fiber @p f if this rank knows it, else null.
    const Known *find(const std::size_t f) const
    {
      const auto it = std::lower_bound(known.begin(), known.end(), f,
                                       [](const Known &k, const std::size_t x) { return k.fiber < x; });
      return it == known.end() || it->fiber != f ? nullptr : &*it;
    }

    const Known &at(const std::size_t f) const
    {
      if (const Known *k = find(f))
        return *k;
      throw std::logic_error("fiber catalog: fiber " + std::to_string(f) +
                             " is not among the fibers this rank knows (localize() first)");
    }

    /// The fibers of the records in @p sources (each record once).
    void take(const std::vector<const std::vector<double> *> &sources)
    {
      std::map<std::size_t, const double *> by_fiber;
      for (const auto *records : sources)
        for (std::size_t k = 0; k < records->size(); k += record_size((*records)[k + 4]))
          by_fiber.emplace(std::size_t((*records)[k]), records->data() + k);
      known.clear();
      std::vector<Entry> entries;
      for (const auto &[f, r] : by_fiber)
        {
          known.push_back(Known{f, static_cast<long long>(r[1]), std::size_t(r[2]), std::size_t(r[3])});
          for (std::size_t j = 0; j < std::size_t(r[4]); ++j)
            {
              const double *run = r + 5 + 7 * j;
              entries.emplace_back(dealii::BoundingBox<3>(std::make_pair(dealii::Point<3>(run[0], run[1], run[2]),
                                                                         dealii::Point<3>(run[3], run[4], run[5]))),
                                   std::make_pair(unsigned(f), unsigned(run[6])));
            }
        }
      n_entries = entries.size();
      tree      = dealii::pack_rtree(entries);
    }

    /// A fiber's record, in doubles: its number, key, first node, node
    /// count, run count, then per run the lower and upper corner of its box
    /// and its first segment.
    static std::size_t record_size(const double n_runs) { return 5 + 7 * std::size_t(n_runs); }
  };

  void RemadeFiberCatalog::Share::add(const Fiber &f, const long long key)
  {
    const auto n = static_cast<unsigned>(keys.size());
    keys.push_back(key);
    n_nodes.push_back(f.nodes.size());
    lengths.push_back(f.arc_lengths().back());
    std::vector<RunEntry> entries;
    add_run_boxes(f.nodes, n, Index::segments_per_run, entries);
    for (const auto &[run_box, where] : entries)
      {
        const auto &[lo, hi] = run_box.get_boundary_points();
        runs.insert(runs.end(), {lo[0], lo[1], lo[2], hi[0], hi[1], hi[2], double(where.first), double(where.second)});
      }
    for (const auto &x : f.nodes)
      merge(box, any, x);
  }

  namespace
  {
    /// Whether a line (its comment dropped) starts with the word `fiber`.
    bool is_fiber_line(const std::string &line)
    {
      std::istringstream words(line.substr(0, line.find('#')));
      std::string        first;
      return (words >> first) && first == "fiber";
    }

    /// Passes the fibers whose `fiber` line starts in bytes [begin, end)
    /// of @p in to @p add, the line at @p begin having the number @p line (a line
    /// that starts before @p begin is its predecessor's: rank 0 reads from
    /// byte 0, so that lines before the first fiber are checked too).
    void index_range(std::istream &in, const std::string &path, const std::streamoff begin, const std::streamoff end,
                     unsigned long line, const std::function<void(Fiber &&, std::streamoff)> &add)
    {
      std::streamoff offset = begin;
      in.clear();
      in.seekg(begin);
      if (begin > 0)
        {
          // Skip to the first line that starts in the range.
          in.seekg(begin - 1);
          if (in.get() != '\n')
            {
              std::string rest;
              std::getline(in, rest);
              offset += std::streamoff(rest.size()) + 1;
              ++line;
            }
          // Then to its first `fiber` line: the lines before it close the
          // fiber of an earlier range and are checked by its reader.
          std::string text;
          while (offset < end)
            {
              const std::streamoff at = in.tellg();
              if (!std::getline(in, text))
                return;
              if (is_fiber_line(text))
                {
                  in.clear();
                  in.seekg(at);
                  break;
                }
              offset += std::streamoff(text.size()) + 1;
              ++line;
            }
          if (offset >= end)
            return;
        }
      read_fibers(
        in, path, offset,
        [&](Fiber &&f, const std::streamoff header) {
          add(std::move(f), header);
          return true;
        },
        line, end);
    }

    /// The number of newlines in bytes [begin, end) of @p in.
    unsigned long count_lines(std::istream &in, const std::streamoff begin, const std::streamoff end)
    {
      in.clear();
      in.seekg(begin);
      std::vector<char> buffer(std::size_t(1) << 20);
      unsigned long     lines = 0;
      for (std::streamoff left = end - begin; left > 0;)
        {
          const auto chunk = std::min<std::streamoff>(left, std::streamoff(buffer.size()));
          in.read(buffer.data(), chunk);
          lines += std::count(buffer.begin(), buffer.begin() + in.gcount(), '\n');
          if (in.gcount() < chunk)
            break;
          left -= chunk;
        }
      return lines;
    }

    /// The sum of @p value over the ranks below this one.
    unsigned long long sum_below(const unsigned long long value, const MPI_Comm comm)
    {
      unsigned long long below = 0;
      MPI_Exscan(&value, &below, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
      return dealii::Utilities::MPI::this_mpi_process(comm) == 0 ? 0 : below;
    }

  } // namespace

  RemadeFiberCatalog::RemadeFiberCatalog()
    : index(std::make_unique<Index>())
  {}

  void RemadeFiberCatalog::throw_first_error(const std::string &message, const MPI_Comm comm)
  {
    // The shares are in file or seed order: the lowest rank's error is the
    // one nearest the start.
    const unsigned n_ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    const unsigned mine    = message.empty() ? n_ranks : dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned from    = dealii::Utilities::MPI::min(mine, comm);
    if (from < n_ranks)
      throw InputError(dealii::Utilities::MPI::broadcast(comm, message, from));
  }

  RemadeFiberCatalog::~RemadeFiberCatalog() = default;

  unsigned RemadeFiberCatalog::block_of(const std::size_t f) const { return block_rank_of(f, all_fibers, n_ranks); }

  void RemadeFiberCatalog::combine(const Share &mine, const MPI_Comm comm)
  {
    n_ranks                       = dealii::Utilities::MPI::n_mpi_processes(comm);
    const unsigned    rank        = dealii::Utilities::MPI::this_mpi_process(comm);
    const std::size_t base        = sum_below(mine.keys.size(), comm); // the number of this share's first fiber
    unsigned long long share_nodes = 0;
    for (const auto n : mine.n_nodes)
      share_nodes += n;
    std::size_t node = sum_below(share_nodes, comm);
    all_fibers       = dealii::Utilities::MPI::sum(mine.keys.size(), comm);
    all_nodes        = dealii::Utilities::MPI::sum(std::size_t(share_nodes), comm);
    // The total length as an exact sum (of lengths rounded to 2^-30 cm),
    // so that it, and the spacing from it, do not depend on the shares.
    unsigned long long share_length = 0, length = 0;
    for (const double l : mine.lengths)
      share_length += length_units(l);
    MPI_Allreduce(&share_length, &length, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    // Each fiber's record to the rank of its block.
    std::map<unsigned, std::vector<double>> records;
    for (std::size_t i = 0, k = 0; i < mine.keys.size(); ++i)
      {
        std::vector<double> &out = records[block_of(base + i)];
        const std::size_t    at  = out.size();
        out.insert(out.end(), {double(base + i), double(mine.keys[i]), double(node), double(mine.n_nodes[i]), 0.0});
        for (; k + 8 <= mine.runs.size() && std::size_t(mine.runs[k + 6]) == i; k += 8)
          {
            out.insert(out.end(), mine.runs.begin() + k, mine.runs.begin() + k + 6);
            out.push_back(mine.runs[k + 7]);
            out[at + 4] += 1;
          }
        node += mine.n_nodes[i];
      }
    home.clear();
    for (const auto &[from, part] : dealii::Utilities::MPI::some_to_some(comm, records))
      home.insert(home.end(), part.begin(), part.end()); // by rank, so by fiber number
    home_start.assign(1, 0);
    for (std::size_t k = 0; k < home.size(); k += Index::record_size(home[k + 4]))
      home_start.push_back(k + Index::record_size(home[k + 4]));
    block_first = all_fibers * rank / n_ranks;
    index->take({&home});
    index->regions.clear();
    // The box of all nodes: the smallest lower and the largest upper corner.
    std::array<double, 6> local, corners;
    local.fill(std::numeric_limits<double>::infinity());
    if (mine.any)
      for (unsigned d = 0; d < 3; ++d)
        {
          local[d]     = mine.box.get_boundary_points().first[d];
          local[d + 3] = -mine.box.get_boundary_points().second[d];
        }
    dealii::Utilities::MPI::min(dealii::ArrayView<const double>(local.data(), 6), comm,
                                dealii::ArrayView<double>(corners.data(), 6));
    if (all_fibers > 0)
      box = dealii::BoundingBox<3>(std::make_pair(dealii::Point<3>(corners[0], corners[1], corners[2]),
                                                  dealii::Point<3>(-corners[3], -corners[4], -corners[5])));
    typical_spacing = spacing_of(box, std::ldexp(double(length), -30));
  }

  void RemadeFiberCatalog::localize(const std::vector<dealii::BoundingBox<3>> &regions,
                                    const std::vector<std::size_t> &fibers, const MPI_Comm comm) const
  {
    const unsigned rank = dealii::Utilities::MPI::this_mpi_process(comm);
    // 1. Every rank's regions (a few boxes per rank), in a tree.
    std::vector<double> corners;
    for (const auto &r : regions)
      for (const auto &x : {r.get_boundary_points().first, r.get_boundary_points().second})
        corners.insert(corners.end(), {x[0], x[1], x[2]});
    using RankBox = std::pair<dealii::BoundingBox<3>, unsigned>;
    std::vector<RankBox> rank_boxes;
    const auto           all_corners = dealii::Utilities::MPI::all_gather(comm, corners);
    for (unsigned r = 0; r < all_corners.size(); ++r)
      if (r != rank) // a rank's own block is known to it anyway
        for (std::size_t k = 0; k + 6 <= all_corners[r].size(); k += 6)
          rank_boxes.emplace_back(
            dealii::BoundingBox<3>(std::make_pair(dealii::Point<3>(all_corners[r][k], all_corners[r][k + 1],
                                                                   all_corners[r][k + 2]),
                                                  dealii::Point<3>(all_corners[r][k + 3], all_corners[r][k + 4],
                                                                   all_corners[r][k + 5]))),
            r);
    const auto ranks_tree = dealii::pack_rtree(rank_boxes);
    // 2. The records of this block's fibers that come near another rank's
    //    regions, to that rank.
    std::map<unsigned, std::vector<double>> near;
    for (std::size_t i = 0; i + 1 < home_start.size(); ++i)
      {
        const double      *r = home.data() + home_start[i];
        std::set<unsigned> to;
        for (std::size_t j = 0; j < std::size_t(r[4]); ++j)
          {
            const double                *run = r + 5 + 7 * j;
            const dealii::BoundingBox<3> run_box(std::make_pair(dealii::Point<3>(run[0], run[1], run[2]),
                                                                dealii::Point<3>(run[3], run[4], run[5])));
            for (auto it = ranks_tree.qbegin(boost::geometry::index::intersects(run_box)); it != ranks_tree.qend();
                 ++it)
              to.insert(it->second);
          }
        for (const unsigned dest : to)
          near[dest].insert(near[dest].end(), r, r + Index::record_size(r[4]));
      }
    // 3. The fibers asked for by number, from their block ranks.
    const std::size_t                            block_end = block_first + home_start.size() - 1;
    std::map<unsigned, std::vector<std::size_t>> asked;
    for (const auto f : fibers)
      if (f < block_first || f >= block_end)
        asked[block_of(f)].push_back(f);
    std::map<unsigned, std::vector<double>> answers;
    for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, asked))
      for (const auto f : list)
        {
          const double *r = home.data() + home_start[f - block_first];
          answers[from].insert(answers[from].end(), r, r + Index::record_size(r[4]));
        }
    const auto got_near   = dealii::Utilities::MPI::some_to_some(comm, near);
    const auto got_asked  = dealii::Utilities::MPI::some_to_some(comm, answers);
    std::vector<const std::vector<double> *> sources{&home};
    for (const auto *got : {&got_near, &got_asked})
      for (const auto &[from, records] : *got)
        sources.push_back(&records);
    index->take(sources);
    index->regions = regions;
    index->beyond  = false;
    // The cache keeps only fibers known now.
    for (auto it = index->cache_order.begin(); it != index->cache_order.end();)
      if (index->find(*it))
        ++it;
      else
        {
          index->cached_bytes -= bytes_of(index->cache.at(*it).nodes);
          index->cache.erase(*it);
          it = index->cache_order.erase(it);
        }
  }

  bool RemadeFiberCatalog::beyond_regions() const { return index->beyond; }

  std::size_t RemadeFiberCatalog::n_known_fibers() const { return index->known.size(); }

  long long RemadeFiberCatalog::key(const std::size_t f) const { return index->at(f).key; }

  std::vector<std::size_t> RemadeFiberCatalog::known_fibers() const
  {
    std::vector<std::size_t> fibers;
    fibers.reserve(index->known.size());
    for (const auto &k : index->known)
      fibers.push_back(k.fiber);
    return fibers;
  }

  std::size_t RemadeFiberCatalog::n_fibers() const { return all_fibers; }
  std::size_t RemadeFiberCatalog::n_nodes() const { return all_nodes; }
  std::size_t RemadeFiberCatalog::n_nodes(const std::size_t f) const { return index->at(f).n; }
  std::size_t RemadeFiberCatalog::first_node(const std::size_t f) const { return index->at(f).first; }

  std::size_t RemadeFiberCatalog::fiber_of_node(const std::size_t node) const
  {
    const auto &known = index->known;
    const auto  it    = std::upper_bound(known.begin(), known.end(), node,
                                         [](const std::size_t x, const Index::Known &k) { return x < k.first; });
    if (it == known.begin() || node >= std::prev(it)->first + std::prev(it)->n)
      throw std::logic_error("fiber catalog: node " + std::to_string(node) +
                             " is not on a fiber this rank knows (localize() first)");
    return std::prev(it)->fiber;
  }

  const Fiber &RemadeFiberCatalog::cached(const std::size_t f) const
  {
    if (const Fiber *kept = kept_fiber(f))
      return *kept;
    Index &x = *index;
    if (const auto it = x.cache.find(f); it != x.cache.end())
      return it->second;
    Fiber made = remake(f);
    if (made.nodes.size() != n_nodes(f))
      throw std::runtime_error("fiber " + std::to_string(f) + " made again has " + std::to_string(made.nodes.size()) +
                               " nodes, not " + std::to_string(n_nodes(f)));
    const std::size_t bytes = bytes_of(made.nodes);
    while (!x.cache.empty() && x.cached_bytes + bytes > Index::cache_bytes)
      {
        x.cached_bytes -= bytes_of(x.cache.at(x.cache_order.front()).nodes);
        x.cache.erase(x.cache_order.front());
        x.cache_order.pop_front();
      }
    x.cached_bytes += bytes;
    x.cache_order.push_back(f);
    return x.cache.emplace(f, std::move(made)).first->second;
  }

  Fiber RemadeFiberCatalog::fiber(const std::size_t f) const { return cached(f); }

  std::vector<FiberPiece> RemadeFiberCatalog::pieces(const dealii::BoundingBox<3> &region) const
  {
    // A box that reaches, within the muscle, beyond the regions this rank
    // knows the fibers of may miss some: the caller hears of it.
    if (index->known.size() < all_fibers && all_fibers > 0)
      {
        const auto &[lo, hi]   = region.get_boundary_points();
        const auto &[blo, bhi] = box.get_boundary_points();
        dealii::Point<3> a, b;
        bool             meets = true;
        for (unsigned d = 0; d < 3; ++d)
          {
            a[d] = std::max(lo[d], blo[d]);
            b[d] = std::min(hi[d], bhi[d]);
            meets = meets && a[d] <= b[d];
          }
        if (meets)
          {
            bool inside = false;
            for (const auto &r : index->regions)
              {
                const auto &[rlo, rhi] = r.get_boundary_points();
                bool in                = true;
                for (unsigned d = 0; d < 3; ++d)
                  in = in && rlo[d] <= a[d] && b[d] <= rhi[d];
                inside = inside || in;
              }
            index->beyond = index->beyond || !inside;
          }
      }
    // Each fiber made (or found in the cache) once per call.
    return pieces_in_runs(
      index->tree, Index::segments_per_run, [this](const std::size_t f) { return index->at(f).first; }, region,
      [this](const std::size_t f) -> const Fiber & { return cached(f); });
  }

  dealii::BoundingBox<3> RemadeFiberCatalog::bounding_box() const { return box; }

  double RemadeFiberCatalog::spacing() const { return typical_spacing; }

  std::size_t RemadeFiberCatalog::memory_consumption() const
  {
    std::size_t bytes = sizeof(*this) + own_bytes() + bytes_of(home) + bytes_of(home_start) + sizeof(Index) +
                        bytes_of(index->known) + index->n_entries * sizeof(Index::Entry) + bytes_of(index->regions);
    for (const auto &[f, fiber] : index->cache)
      bytes += sizeof(f) + sizeof(fiber) + bytes_of(fiber.nodes);
    return bytes;
  }

  // ----------------------------------------------------------------- file

  FileFiberCatalog::FileFiberCatalog(const std::string &file, const MPI_Comm comm)
    : path(file)
    , in(std::make_unique<std::ifstream>(file))
  {
    // Each rank reads an equal share of the file's bytes, the fibers that
    // start in it: the file is read once over all ranks, not once per rank.
    std::string error = *in ? "" : path + ": the fiber file cannot be opened";
    throw_first_error(error, comm);
    in->seekg(0, std::ios::end);
    const std::streamoff size  = in->tellg();
    const unsigned       rank  = dealii::Utilities::MPI::this_mpi_process(comm);
    const unsigned       ranks = dealii::Utilities::MPI::n_mpi_processes(comm);
    const std::streamoff begin = size / ranks * rank + std::min<std::streamoff>(rank, size % ranks);
    const std::streamoff end   = begin + size / ranks + (std::streamoff(rank) < size % ranks ? 1 : 0);
    // The line number at the share's first byte, from the newlines before it.
    const unsigned long lines_before = sum_below(count_lines(*in, begin, end), comm);
    Share               mine;
    try
      {
        index_range(*in, path, begin, end, lines_before + 1,
                    [&](Fiber &&f, const std::streamoff header) { mine.add(f, header); });
      }
    catch (const InputError &e)
      {
        error = e.what();
      }
    throw_first_error(error, comm);
    combine(mine, comm);
    if (n_fibers() == 0)
      throw InputError(path + ": no fibers in the file");
  }

  FileFiberCatalog::~FileFiberCatalog() = default;

  Fiber FileFiberCatalog::remake(const std::size_t f) const
  {
    in->clear();
    in->seekg(key(f));
    Fiber read;
    read_fibers(*in, path, key(f), [&](Fiber &&fiber, std::streamoff) {
      read = std::move(fiber);
      return false;
    });
    if (read.nodes.size() != n_nodes(f))
      throw InputError(path + ": the fiber file changed while the run read it");
    return read;
  }

  std::size_t FileFiberCatalog::own_bytes() const { return path.capacity() + sizeof(std::ifstream); }

  std::size_t piece_bytes(const std::vector<FiberPiece> &pieces)
  {
    std::size_t bytes = sizeof(pieces) + sizeof(FiberPiece) * pieces.size();
    for (const auto &p : pieces)
      bytes += sizeof(Point) * p.nodes.size();
    return bytes;
  }

  dealii::BoundingBox<3> bounding_box_of(const std::vector<Point> &nodes, const std::size_t first,
                                         const std::size_t last)
  {
    dealii::BoundingBox<3> box(std::make_pair(point(nodes[first]), point(nodes[first])));
    for (std::size_t i = first + 1; i <= last; ++i)
      box.merge_with(dealii::BoundingBox<3>(std::make_pair(point(nodes[i]), point(nodes[i]))));
    return box;
  }
} // namespace myocem::fibers
