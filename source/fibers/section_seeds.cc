#include <myocem/base/input_error.h>
#include <myocem/fibers/fiber_catalog.h>
#include <myocem/fibers/section_seeds.h>

#include <deal.II/base/mpi.h>

#include <boost/geometry/geometries/box.hpp>
#include <boost/geometry/geometries/point.hpp>
#include <boost/geometry/index/rtree.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace myocem::fibers
{
  namespace
  {
    using Key = unsigned long long;
    __extension__ using Wide = __int128; ///< for N Σ c² − M², up to 2^65
    constexpr long long offset  = 1LL << 20; ///< lattice indices from −2^20 to 2^20 − 1
    constexpr Key       key_end = 1ULL << 42;

    /// The Z-order key of lattice point (i, j): their bits interleaved.
    Key morton(const long long i, const long long j)
    {
      const auto a = static_cast<Key>(i + offset), b = static_cast<Key>(j + offset);
      Key        key = 0;
      for (unsigned bit = 0; bit < 21; ++bit)
        key |= ((a >> bit) & 1ULL) << (2 * bit) | ((b >> bit) & 1ULL) << (2 * bit + 1);
      return key;
    }

    std::array<double, 2> lattice_point(const Key key)
    {
      long long a = 0, b = 0;
      for (unsigned bit = 0; bit < 21; ++bit)
        {
          a |= static_cast<long long>((key >> (2 * bit)) & 1ULL) << bit;
          b |= static_cast<long long>((key >> (2 * bit + 1)) & 1ULL) << bit;
        }
      return {{double(a - offset), double(b - offset)}};
    }

    /// The blocks of the seed numbers: rank r keeps [N r / P, N (r + 1) / P).
    struct Blocks
    {
      std::size_t N;
      unsigned    P;
      std::size_t first(const unsigned r) const { return std::size_t(N * std::size_t(r) / P); }
      unsigned    rank_of(const std::size_t s) const { return block_rank_of(s, N, P); }
    };

    /// The starting seeds of this rank's block: the samples at positions
    /// ⌊(s + 1/2) M / N⌋ of the Z-order curve through the samples of all
    /// ranks, found without gathering them (see SectionSeeds). On return
    /// @p keys are those of this rank's range of the curve, in its order.
    std::vector<std::array<double, 2>> starting_seeds(std::vector<Key> &keys, const std::size_t M, const Blocks &blocks,
                                                      const MPI_Comm comm)
    {
      const unsigned P = blocks.P, rank = dealii::Utilities::MPI::this_mpi_process(comm);
      std::sort(keys.begin(), keys.end());
      // Cuts of the curve: cut[r] is the smallest key with M r / P keys below it.
      std::vector<Key> lo(P + 1, 0), hi(P + 1, key_end);
      lo[P] = key_end;
      hi[0] = 0;
      for (bool open = P > 1; open;)
        {
          std::vector<Key> below(P + 1, 0);
          for (unsigned r = 1; r < P; ++r)
            below[r] = Key(std::lower_bound(keys.begin(), keys.end(), (lo[r] + hi[r]) / 2) - keys.begin());
          MPI_Allreduce(MPI_IN_PLACE, below.data(), int(below.size()), MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
          open  = false;
          for (unsigned r = 1; r < P; ++r)
            if (lo[r] < hi[r])
              {
                const Key mid = (lo[r] + hi[r]) / 2;
                if (below[r] >= Key(M) * r / P)
                  hi[r] = mid;
                else
                  lo[r] = mid + 1;
                open = open || lo[r] < hi[r];
              }
        }
      const std::vector<Key> &cut = lo;
      std::map<unsigned, std::vector<Key>> to_range;
      for (const Key k : keys)
        to_range[unsigned(std::upper_bound(cut.begin() + 1, cut.begin() + P, k) - (cut.begin() + 1))].push_back(k);
      keys = {};
      {
        const auto received = dealii::Utilities::MPI::some_to_some(comm, to_range);
        to_range.clear();
        for (const auto &[from, part] : received)
          keys.insert(keys.end(), part.begin(), part.end());
      }
      std::sort(keys.begin(), keys.end());

      // This rank holds the curve's positions [M r / P, M (r + 1) / P).
      const std::size_t begin = std::size_t(Key(M) * rank / P), N = blocks.N;
      const auto        position = [&](const std::size_t s) {
        return std::min(M - 1, std::size_t((s + 0.5) * M / N));
      };
      std::size_t s = 0;
      for (std::size_t step = std::size_t(1) << 62; step > 0; step /= 2) // the first s at or after begin
        if (s + step <= N && position(s + step - 1) < begin)
          s += step;
      std::map<unsigned, std::vector<double>> to_block;
      for (; s < N && position(s) < begin + keys.size(); ++s)
        {
          const auto X = lattice_point(keys[position(s) - begin]);
          to_block[blocks.rank_of(s)].insert(to_block[blocks.rank_of(s)].end(), {double(s), X[0], X[1]});
        }
      std::vector<std::array<double, 2>> mine(blocks.first(rank + 1) - blocks.first(rank));
      for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, to_block))
        for (std::size_t k = 0; k + 2 < list.size(); k += 3)
          mine[std::size_t(list[k]) - blocks.first(rank)] = {{list[k + 1], list[k + 2]}};
      return mine;
    }

    namespace bg = boost::geometry;
    using Point2 = bg::model::point<double, 2, bg::cs::cartesian>;
    using Box2   = bg::model::box<Point2>;

    /// The samples of this rank with their nearest seeds, and the seeds
    /// they needed from other ranks.
    class Assignment
    {
    public:
      /// @p keys: the Z-order keys of @p samples, in the curve's order.
      Assignment(const std::vector<std::array<double, 2>> &samples, const std::vector<Key> &keys, const Blocks &blocks,
                 const MPI_Comm comm)
        : samples(samples)
        , blocks(blocks)
        , comm(comm)
        , rank(dealii::Utilities::MPI::this_mpi_process(comm))
      {
        // A range of the curve can jump across the section (where it
        // crosses the edge of a large quadrant), so its samples are covered
        // by at most 16 boxes: the bounding boxes of its samples in each of
        // the aligned squares of the smallest side 2^level that the range
        // spans at most 16 of (at half the side it spans more than 16, so
        // the squares are about the range's size).
        for (const auto &x : samples)
          x0 = std::min(x0, x[0]), y0 = std::min(y0, x[1]), x1 = std::max(x1, x[0]), y1 = std::max(y1, x[1]);
        std::vector<double> mine;
        if (!keys.empty())
          {
            unsigned level = 0;
            while (level < 21 && (keys.back() >> (2 * level)) - (keys.front() >> (2 * level)) >= 16)
              ++level;
            for (std::size_t k = 0; k < keys.size();)
              {
                std::array<double, 4> box{{1e300, 1e300, -1e300, -1e300}};
                const Key             square = keys[k] >> (2 * level);
                for (; k < keys.size() && (keys[k] >> (2 * level)) == square; ++k)
                  box = {{std::min(box[0], samples[k][0]), std::min(box[1], samples[k][1]),
                          std::max(box[2], samples[k][0]), std::max(box[3], samples[k][1])}};
                mine.insert(mine.end(), box.begin(), box.end());
              }
          }
        const auto                             all = dealii::Utilities::MPI::all_gather(comm, mine);
        std::vector<std::pair<Box2, unsigned>> boxes;
        for (unsigned r = 0; r < all.size(); ++r)
          for (std::size_t b = 0; b + 3 < all[r].size(); b += 4)
            boxes.emplace_back(Box2(Point2(all[r][b], all[r][b + 1]), Point2(all[r][b + 2], all[r][b + 3])), r);
        ranks = Tree(boxes.begin(), boxes.end());
      }

      /// Collective: each sample of this rank to its nearest seed of all
      /// ranks' blocks (@p block: this rank's), the margin grown until it
      /// is sure. Returns the largest distance of a sample to its seed.
      double assign(const std::vector<std::array<double, 2>> &block, double &margin)
      {
        for (;; margin *= 2)
          {
            gather_near(block, margin);
            double radius = 0;
            for (std::size_t k = 0; k < samples.size(); ++k)
              radius = std::max(radius, nearest(k));
            // A seed the rank did not receive lies farther than the margin
            // from every one of its samples.
            if (dealii::Utilities::MPI::min(radius < margin ? 1 : 0, comm) == 1)
              return dealii::Utilities::MPI::max(radius, comm);
          }
      }

      /// The seed numbers near this rank's samples and their places.
      std::vector<std::size_t>           near_number;
      std::vector<std::array<double, 2>> near_place;
      /// For each sample, the index into near_* of its seed.
      std::vector<unsigned> seed_of;
      std::size_t           max_received = 0;

    private:
      void gather_near(const std::vector<std::array<double, 2>> &block, const double margin)
      {
        std::map<unsigned, std::vector<double>> send;
        for (std::size_t s = 0; s < block.size(); ++s)
          {
            const Box2 around(Point2(block[s][0] - margin, block[s][1] - margin),
                              Point2(block[s][0] + margin, block[s][1] + margin));
            to.clear();
            for (auto it = ranks.qbegin(bg::index::intersects(around)); it != ranks.qend(); ++it)
              to.push_back(it->second);
            std::sort(to.begin(), to.end());
            to.erase(std::unique(to.begin(), to.end()), to.end()); // a rank of several boxes once
            for (const unsigned r : to)
              send[r].insert(send[r].end(), {double(blocks.first(rank) + s), block[s][0], block[s][1]});
          }
        near_number.clear();
        near_place.clear();
        for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, send))
          for (std::size_t k = 0; k + 2 < list.size(); k += 3)
            {
              near_number.push_back(std::size_t(list[k]));
              near_place.push_back({{list[k + 1], list[k + 2]}});
            }
        max_received = std::max(max_received, near_number.size());
        build_buckets(margin);
      }

      /// Buckets of the near seeds on a grid of side about the margin, as
      /// one array in the order of the buckets.
      void build_buckets(const double margin)
      {
        width = std::max(1.0, margin / 2);
        nx    = samples.empty() ? 1 : long((x1 - x0) / width) + 1;
        ny    = samples.empty() ? 1 : long((y1 - y0) / width) + 1;
        bucket_start.assign(nx * ny + 1, 0);
        for (const auto &x : near_place)
          ++bucket_start[bx(x[0]) * ny + by(x[1]) + 1];
        for (long b = 0; b < nx * ny; ++b)
          bucket_start[b + 1] += bucket_start[b];
        bucket_seed.resize(near_place.size());
        std::vector<unsigned> fill(bucket_start.begin(), bucket_start.end() - 1);
        for (unsigned q = 0; q < near_place.size(); ++q)
          bucket_seed[fill[bx(near_place[q][0]) * ny + by(near_place[q][1])]++] = q;
        seed_of.assign(samples.size(), 0);
      }
      long bx(const double x) const { return std::clamp(long(std::floor((x - x0) / width)), 0L, nx - 1); }
      long by(const double y) const { return std::clamp(long(std::floor((y - y0) / width)), 0L, ny - 1); }

      /// The nearest of the near seeds to sample k (rings of buckets until
      /// the seed found is nearer than the next ring; a seed clamped into an
      /// edge bucket is only farther than its bucket says). The distance is
      /// hypot()'s, which decides ties; it is taken only of the seeds whose
      /// squared distance is within its round-off of the least (hypot() is
      /// slow).
      double nearest(const std::size_t k)
      {
        const auto &x  = samples[k];
        const long  cx = bx(x[0]), cy = by(x[1]);
        double      least = 1e300 * 1e300; // inf: the least squared distance
        candidates.clear();
        for (long r = 0; r <= std::max(nx, ny); ++r)
          {
            for (long i = std::max(0L, cx - r); i <= std::min(nx - 1, cx + r); ++i)
              for (long j = std::max(0L, cy - r); j <= std::min(ny - 1, cy + r); ++j)
                if (std::max(std::labs(i - cx), std::labs(j - cy)) == r)
                  for (unsigned b = bucket_start[i * ny + j]; b < bucket_start[i * ny + j + 1]; ++b)
                    {
                      const unsigned q  = bucket_seed[b];
                      const double   dx = x[0] - near_place[q][0], dy = x[1] - near_place[q][1];
                      const double   squared = dx * dx + dy * dy;
                      if (squared <= least * (1 + 1e-12))
                        candidates.emplace_back(squared, q);
                      least = std::min(least, squared);
                    }
            if (std::sqrt(least) * (1 + 1e-12) < r * width)
              break;
          }
        double   best = 1e300;
        unsigned who  = 0;
        for (const auto &[squared, q] : candidates)
          if (squared <= least * (1 + 1e-12))
            {
              const double d = std::hypot(x[0] - near_place[q][0], x[1] - near_place[q][1]);
              if (d < best || (d == best && near_number[q] < near_number[who]))
                best = d, who = q;
            }
        seed_of[k] = who;
        return best;
      }

      const std::vector<std::array<double, 2>>  &samples;
      const Blocks                               &blocks;
      MPI_Comm                                    comm;
      unsigned                                    rank;
      using Tree = bg::index::rtree<std::pair<Box2, unsigned>, bg::index::quadratic<16>>;
      Tree                                        ranks; ///< the boxes of the ranks' samples, with their rank
      double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300; ///< the samples' bounding box
      double width = 1;                                         ///< of a bucket
      long                                        nx = 1, ny = 1;
      std::vector<unsigned>                       bucket_start, bucket_seed;
      std::vector<std::pair<double, unsigned>>    candidates; ///< of the sample under way
      std::vector<unsigned>                       to;         ///< the ranks near the seed under way
    };

    /// Sends a record per seed to the seed's rank, which sums those of
    /// each seed of its block: integers, in any order the same.
    template <std::size_t n>
    std::vector<std::array<long long, n>> sum_on_blocks(const std::vector<std::size_t>           &numbers,
                                                        const std::vector<std::array<long long, n>> &records,
                                                        const Blocks &blocks, const MPI_Comm comm)
    {
      std::map<unsigned, std::vector<long long>> send;
      for (std::size_t q = 0; q < records.size(); ++q)
        {
          const std::size_t s = numbers[q];
          const auto       &rec = records[q];
          if (rec.back() == 0)
            continue; // no samples
          auto &out = send[blocks.rank_of(s)];
          out.push_back((long long)s);
          out.insert(out.end(), rec.begin(), rec.end());
        }
      const unsigned                        rank = dealii::Utilities::MPI::this_mpi_process(comm);
      std::vector<std::array<long long, n>> sum(blocks.first(rank + 1) - blocks.first(rank));
      for (auto &x : sum)
        x.fill(0);
      for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, send))
        for (std::size_t k = 0; k + n < list.size(); k += n + 1)
          {
            auto &x = sum[std::size_t(list[k]) - blocks.first(rank)];
            for (std::size_t c = 0; c < n; ++c)
              x[c] += list[k + 1 + c];
          }
      return sum;
    }
  } // namespace

  SectionSeeds place_section_seeds(const std::vector<std::array<long long, 2>> &lattice, const std::size_t N,
                                   const unsigned lloyd_iterations, const MPI_Comm comm)
  {
    const unsigned P = dealii::Utilities::MPI::n_mpi_processes(comm), rank = dealii::Utilities::MPI::this_mpi_process(comm);
    const Blocks   blocks{N, P};
    SectionSeeds   out;
    out.n_seeds    = N;
    out.first_seed = blocks.first(rank);
    unsigned long long all_samples = lattice.size();
    MPI_Allreduce(MPI_IN_PLACE, &all_samples, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    const std::size_t M = all_samples;
    out.samples         = M;
    if (N == 0 || M < 4 * N)
      throw RunError("Laplace fibers: too few samples of the section for the fiber count");

    std::vector<Key> keys;
    int              beyond = 0;
    for (const auto &[i, j] : lattice)
      {
        beyond = beyond || i < -offset || i >= offset || j < -offset || j >= offset;
        keys.push_back(morton(i, j));
      }
    if (dealii::Utilities::MPI::max(beyond, comm) > 0)
      throw RunError("Laplace fibers: a lattice point of the section lies 2^20 spacings or more from its centre");
    std::vector<std::array<double, 2>> seeds = starting_seeds(keys, M, blocks, comm);

    // From here on each rank works on the samples of its range of the
    // curve, M / P of them in a compact region, wherever the cells put them.
    std::vector<std::array<double, 2>> samples; // lattice points (i, j), integers
    samples.reserve(keys.size());
    for (const Key k : keys)
      samples.push_back(lattice_point(k));
    const auto index = [&](const std::size_t k) {
      return std::array<long long, 2>{{(long long)samples[k][0], (long long)samples[k][1]}};
    };
    out.samples_here   = samples.size();

    const double spacing = std::sqrt(double(M) / N);
    double       margin  = 2 * spacing + 2;
    Assignment   near(samples, keys, blocks, comm);
    keys = {};
    const auto   margin_after = [&](const double radius) { return std::max(2 * spacing + 2, 1.5 * radius + 2); };
    for (unsigned it = 0; it < lloyd_iterations; ++it)
      {
        margin = margin_after(near.assign(seeds, margin));
        // The centroid of each seed's samples: integer sums on its rank.
        std::vector<std::array<long long, 3>> sums(near.near_number.size(), {{0, 0, 0}});
        for (std::size_t k = 0; k < samples.size(); ++k)
          {
            auto &x = sums[near.seed_of[k]];
            x[0] += index(k)[0], x[1] += index(k)[1], x[2] += 1;
          }
        const auto total = sum_on_blocks(near.near_number, sums, blocks, comm);
        for (std::size_t s = 0; s < seeds.size(); ++s)
          if (total[s][2] > 0)
            seeds[s] = {{double(total[s][0]) / double(total[s][2]), double(total[s][1]) / double(total[s][2])}};
      }

    // Each seed onto its nearest own sample: the least (distance, i, j).
    margin = margin_after(near.assign(seeds, margin));
    {
      using Candidate = std::pair<double, std::array<long long, 2>>; // (distance, i, j)
      std::vector<Candidate> best(near.near_number.size(), {1e300, {{0, 0}}});
      for (std::size_t k = 0; k < samples.size(); ++k)
        {
          const unsigned q = near.seed_of[k];
          const double   d = std::hypot(samples[k][0] - near.near_place[q][0], samples[k][1] - near.near_place[q][1]);
          best[q]          = std::min(best[q], Candidate(d, index(k)));
        }
      std::map<unsigned, std::vector<double>> send;
      for (std::size_t q = 0; q < best.size(); ++q)
        if (best[q].first < 1e300)
          {
            const std::size_t s = near.near_number[q];
            send[blocks.rank_of(s)].insert(send[blocks.rank_of(s)].end(),
                                           {double(s), best[q].first, double(best[q].second[0]),
                                            double(best[q].second[1])});
          }
      std::vector<Candidate> mine(seeds.size(), {1e300, {{0, 0}}});
      for (const auto &[from, list] : dealii::Utilities::MPI::some_to_some(comm, send))
        for (std::size_t k = 0; k + 3 < list.size(); k += 4)
          {
            const auto candidate = std::make_pair(list[k + 1], std::array<long long, 2>{{(long long)list[k + 2], (long long)list[k + 3]}});
            auto      &m         = mine[std::size_t(list[k]) - out.first_seed];
            m                    = std::min(m, candidate);
          }
      for (std::size_t s = 0; s < seeds.size(); ++s)
        if (mine[s].first < 1e300)
          seeds[s] = {{double(mine[s].second[0]), double(mine[s].second[1])}};
    }

    // How evenly they cover the section: the covering radius and the
    // spread of the counts of their samples, from integer sums.
    out.covering_radius = near.assign(seeds, margin);
    std::vector<std::array<long long, 1>> counts(near.near_number.size(), {{0}});
    for (std::size_t k = 0; k < samples.size(); ++k)
      counts[near.seed_of[k]][0] += 1;
    unsigned long long squares = 0; // at most M^2 < 2^53 for M ≤ 5 million
    for (const auto &c : sum_on_blocks(near.near_number, counts, blocks, comm))
      squares += (unsigned long long)(c[0] * c[0]);
    MPI_Allreduce(MPI_IN_PLACE, &squares, 1, MPI_UNSIGNED_LONG_LONG, MPI_SUM, comm);
    // sqrt(variance) / mean with mean M / N: sqrt(N Σ c² − M²) / M, exactly.
    const Wide spread  = Wide(N) * squares - Wide(M) * M;
    out.area_variation    = std::sqrt(double(spread)) / double(M);
    out.mean_spacing           = spacing;
    out.seeds                  = std::move(seeds);
    out.max_seeds_received     = near.max_received;
    return out;
  }
} // namespace myocem::fibers
