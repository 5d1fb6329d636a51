#ifndef MYOCEM_FIBERS_FIBER_CATALOG_H
#define MYOCEM_FIBERS_FIBER_CATALOG_H

#include <myocem/fibers/fiber_set.h>

#include <deal.II/base/bounding_box.h>
#include <deal.II/grid/tria.h>

#include <mpi.h>

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace myocem::fibers
{
  /// Consecutive nodes [first, first + nodes.size()) of fiber @p fiber; the
  /// first of them has the number @p first_global in the global node
  /// numbering (fiber after fiber).
  struct FiberPiece
  {
    std::size_t        fiber        = 0;
    std::size_t        first        = 0;
    std::size_t        first_global = 0;
    std::vector<Point> nodes; ///< reference positions, cm
  };

  /**
   * The fibers of a muscle, looked up by number or by region, so that a
   * rank can take the fibers it owns and the pieces of fibers near its
   * subdomain without the geometry of all fibers: box fibers are computed
   * from their number (BoxFiberCatalog, nothing stored), fibers from a file
   * are read again from it where needed (FileFiberCatalog), fibers from a
   * Laplace potential are kept by the blocks of their numbers and sent where
   * needed (LaplaceFiberCatalog),
   * a list is kept in full (ListFiberCatalog). A motor-neuron pool's units
   * and types come on top of any of them (MotorUnitFiberCatalog, a unit
   * per fiber).
   */
  class FiberCatalog
  {
  public:
    virtual ~FiberCatalog() = default;

    virtual std::size_t n_fibers() const = 0;
    /// The nodes of all fibers.
    virtual std::size_t n_nodes() const = 0;
    virtual std::size_t n_nodes(std::size_t fiber) const = 0;
    /// The global number of the fiber's node 0.
    virtual std::size_t first_node(std::size_t fiber) const = 0;
    /// The fiber that holds global node @p node.
    virtual std::size_t fiber_of_node(std::size_t node) const = 0;
    virtual Fiber       fiber(std::size_t fiber) const = 0;
    /// The pieces of every fiber whose segments' bounding boxes meet
    /// @p box (closed), each a maximal run of such segments with its end
    /// nodes; by fiber, then by first node.
    virtual std::vector<FiberPiece> pieces(const dealii::BoundingBox<3> &box) const = 0;
    /// The bounding box of all nodes.
    virtual dealii::BoundingBox<3> bounding_box() const = 0;
    /// A length of the order of the distance between neighbouring fibers
    /// (cm): the first margin of the searches for nearby fibers.
    virtual double spacing() const = 0;
    /// Bytes this object holds.
    virtual std::size_t memory_consumption() const = 0;
    /// Collective over @p comm: the fibers this rank can be asked about
    /// (by number, node or region) until the next call. A rank always
    /// knows the fibers of its block of the numbering, [n r / P,
    /// n (r + 1) / P); beside them, those whose segments come near one of
    /// @p regions (its cells, grown by the margin of its searches) and
    /// those numbered in @p fibers (the ones it owns). Catalogs that
    /// compute or keep every fiber (box, list) know all of them and do
    /// nothing.
    virtual void localize(const std::vector<dealii::BoundingBox<3>> &regions, const std::vector<std::size_t> &fibers,
                          MPI_Comm comm) const;
    /// Whether pieces() was asked, since the last localize(), for a box
    /// that reaches beyond its regions (within the bounding box of all
    /// nodes), so that it may have left out fibers there: a collective
    /// caller then localizes to larger regions and asks again.
    virtual bool beyond_regions() const;
  };

  /// The rank whose block of the numbering, [n r / P, n (r + 1) / P) for
  /// @p n numbers and @p n_ranks ranks P, holds number @p f.
  unsigned block_rank_of(std::size_t f, std::size_t n, unsigned n_ranks);

  /// The bounding box of the locally owned active cells of @p mesh, grown
  /// by @p margin (cm) on every side: none if the rank owns no cell.
  std::vector<dealii::BoundingBox<3>> owned_region(const dealii::Triangulation<3> &mesh, double margin);

  /// Box fibers (make_box_fibers()), each computed from its number.
  class BoxFiberCatalog : public FiberCatalog
  {
  public:
    explicit BoxFiberCatalog(const BoxFibers &box);
    std::size_t             n_fibers() const override;
    std::size_t             n_nodes() const override;
    std::size_t             n_nodes(std::size_t fiber) const override;
    std::size_t             first_node(std::size_t fiber) const override;
    std::size_t             fiber_of_node(std::size_t node) const override;
    Fiber                   fiber(std::size_t fiber) const override;
    std::vector<FiberPiece> pieces(const dealii::BoundingBox<3> &box) const override;
    dealii::BoundingBox<3>  bounding_box() const override;
    double                  spacing() const override;
    std::size_t             memory_consumption() const override;

  private:
    /// Node i of the fiber in compartment c at grid place (j, k).
    Point node(unsigned c, unsigned j, unsigned k, unsigned i) const;

    BoxFibers box;
    unsigned  elements; ///< per fiber
  };

  /// Fibers given as a list, kept in full.
  class ListFiberCatalog : public FiberCatalog
  {
  public:
    explicit ListFiberCatalog(std::vector<Fiber> fibers);
    ~ListFiberCatalog() override;
    std::size_t             n_fibers() const override;
    std::size_t             n_nodes() const override;
    std::size_t             n_nodes(std::size_t fiber) const override;
    std::size_t             first_node(std::size_t fiber) const override;
    std::size_t             fiber_of_node(std::size_t node) const override;
    Fiber                   fiber(std::size_t fiber) const override;
    std::vector<FiberPiece> pieces(const dealii::BoundingBox<3> &box) const override;
    dealii::BoundingBox<3>  bounding_box() const override;
    double                  spacing() const override;
    std::size_t             memory_consumption() const override;

  private:
    struct Runs;
    std::vector<Fiber>       all;
    std::vector<std::size_t> first; ///< global number of each fiber's node 0, and the total
    std::unique_ptr<Runs>    runs;  ///< an R-tree of boxes around runs of segments
    dealii::BoundingBox<3>   box;   ///< of all nodes
    double                   typical_spacing = 1;
  };

  /**
   * Fibers made again where they are needed instead of kept whole (read
   * from a file, or sent by the rank that keeps them): the base of
   * FileFiberCatalog and LaplaceFiberCatalog. The ranks make the fibers between them once, each
   * a share of them, and combine() what they found into a directory spread
   * over the ranks: rank r keeps the record of every fiber of its block of
   * the numbering, [n r / P, n (r + 1) / P): a key (what remake() needs to
   * make it again), its node numbers and a box around every run of 128
   * segments (below 1 B per node, where the nodes take 24). localize()
   * brings a rank the records of the fibers near its cells and of those it
   * owns from their block ranks; no rank holds a record, a number or a box
   * per fiber of the muscle. fiber() and pieces() make the fibers they need
   * again and keep the latest of them, 64 MiB of nodes at most, whatever
   * the muscle's size. Asked about a fiber it does not know, a rank throws
   * (a programming error: localize() first).
   */
  class RemadeFiberCatalog : public FiberCatalog
  {
  public:
    ~RemadeFiberCatalog() override;
    std::size_t             n_fibers() const override;
    std::size_t             n_nodes() const override;
    std::size_t             n_nodes(std::size_t fiber) const override;
    std::size_t             first_node(std::size_t fiber) const override;
    std::size_t             fiber_of_node(std::size_t node) const override;
    Fiber                   fiber(std::size_t fiber) const override;
    std::vector<FiberPiece> pieces(const dealii::BoundingBox<3> &box) const override;
    dealii::BoundingBox<3>  bounding_box() const override;
    double                  spacing() const override;
    std::size_t             memory_consumption() const override;
    void                    localize(const std::vector<dealii::BoundingBox<3>> &regions,
                                     const std::vector<std::size_t> &fibers, MPI_Comm comm) const override;
    bool                    beyond_regions() const override;
    /// The number of fibers this rank knows now.
    std::size_t n_known_fibers() const;

  protected:
    /// What one rank made of the fibers, in their order.
    struct Share
    {
      std::vector<long long>   keys;
      std::vector<std::size_t> n_nodes;
      std::vector<double>      lengths;
      std::vector<double>      runs; ///< per run box: lower and upper corner, fiber in the share, first segment
      dealii::BoundingBox<3>   box;
      bool                     any = false;
      void                     add(const Fiber &fiber, long long key);
    };

    RemadeFiberCatalog();
    /// Collective over @p comm: the shares of all ranks in rank order
    /// become the catalog's fibers, numbered in that order, their records
    /// on the ranks of their blocks.
    void combine(const Share &mine, MPI_Comm comm);
    /// Throws, on every rank, the InputError @p message of the lowest rank
    /// that has one (empty: none). Collective over @p comm.
    static void throw_first_error(const std::string &message, MPI_Comm comm);
    /// The key of fiber @p f (one this rank knows).
    long long key(std::size_t f) const;
    /// The numbers of the fibers this rank knows now, ascending.
    std::vector<std::size_t> known_fibers() const;
    /// Fiber @p f made again (from key(f)).
    virtual Fiber remake(std::size_t f) const = 0;
    /// Fiber @p f where the derived class keeps it whole (then it is
    /// neither remade nor cached); nullptr: remake() it.
    virtual const Fiber *kept_fiber(std::size_t) const { return nullptr; }
    /// Bytes the derived class holds beyond this one's.
    virtual std::size_t own_bytes() const = 0;

  private:
    struct Index;
    /// Fiber @p f as the derived class keeps it, or from the cache, or remade.
    const Fiber &cached(std::size_t f) const;
    /// The block rank of fiber @p f.
    unsigned block_of(std::size_t f) const;

    std::size_t              all_fibers = 0;
    std::size_t              all_nodes  = 0;
    unsigned                 n_ranks    = 1;
    std::size_t              block_first = 0; ///< this rank's block: [block_first, block_first + home_start.size() - 1)
    std::vector<double>      home;            ///< the records of the block's fibers, back to back
    std::vector<std::size_t> home_start;      ///< where each record starts in home, and its end
    std::unique_ptr<Index>   index;           ///< the fibers known now, an R-tree of their boxes, the cache
    dealii::BoundingBox<3>   box;
    double                   typical_spacing = 1;
  };

  /**
   * Fibers from a fiber file (read_fiber_file()'s format), read again
   * where they are needed: the constructor reads the file once over all
   * ranks (each rank an equal share of its bytes, the fibers whose `fiber`
   * line starts in it), checking it as read_fiber_file() does; the key of
   * a fiber is the byte where its `fiber` line starts. The same fibers,
   * numbers and pieces as a ListFiberCatalog of the file.
   */
  class FileFiberCatalog : public RemadeFiberCatalog
  {
  public:
    /// Collective over @p comm: each rank reads a share of the file's
    /// bytes and the ranks share what they found, so that the file is read
    /// once in all. Throws InputError naming the file and line of what is
    /// wrong, on every rank.
    explicit FileFiberCatalog(const std::string &path, MPI_Comm comm = MPI_COMM_SELF);
    ~FileFiberCatalog() override;

  private:
    Fiber       remake(std::size_t f) const override;
    std::size_t own_bytes() const override;

    std::string                    path;
    std::unique_ptr<std::ifstream> in;
  };

  /// Bytes that @p pieces hold (the set-up geometry the runs report).
  std::size_t piece_bytes(const std::vector<FiberPiece> &pieces);

  /// The bounding box of nodes [first, last] of a polyline (the boxes
  /// around runs of segments that the nearest-fiber searches use).
  dealii::BoundingBox<3> bounding_box_of(const std::vector<Point> &nodes, std::size_t first, std::size_t last);
} // namespace myocem::fibers

#endif
