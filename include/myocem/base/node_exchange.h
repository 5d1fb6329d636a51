#ifndef MYOCEM_BASE_NODE_EXCHANGE_H
#define MYOCEM_BASE_NODE_EXCHANGE_H

#include <mpi.h>

#include <cstddef>
#include <functional>
#include <initializer_list>
#include <vector>

namespace myocem
{
  /**
   * Point-to-point transfer of node values to the ranks that need them:
   * each rank names the global nodes it needs (the fiber nodes its 3D
   * quadrature points interpolate from, those nearest to its EMG
   * conductor's vertices), and gets their values from the ranks that own
   * them, in that order. The pattern is set up once (one consensus
   * exchange of the requests); every exchange() then sends each owner's
   * values once to each rank that asked, with no rank touching the nodes
   * of the whole muscle. Values of a rank's own nodes are copied, not sent.
   */
  class NodeExchange
  {
  public:
    /// @p needed: the global node numbers this rank needs (ascending,
    /// distinct). @p owner_of(g): the rank that holds node g.
    /// @p local_index(g): the position of node g among this rank's nodes,
    /// asked only for nodes this rank holds. Collective.
    NodeExchange(const std::vector<std::size_t> &needed, const std::function<unsigned(std::size_t)> &owner_of,
                 const std::function<std::size_t(std::size_t)> &local_index, MPI_Comm comm);

    /// For each field: @p local values of this rank's nodes in, the values
    /// of the needed nodes (in the order given to the constructor) out.
    /// Both lists have the same length. Collective over the ranks that
    /// share nodes.
    void exchange(std::initializer_list<const std::vector<double> *> local,
                  std::initializer_list<std::vector<double> *>       needed) const;

    std::size_t n_needed() const { return n_needed_nodes; }
    /// Nodes of this rank sent to other ranks per exchange of one field.
    std::size_t n_sent() const;
    /// Ranks this rank sends to, and receives from.
    std::size_t n_targets() const { return targets.size(); }
    std::size_t n_sources() const { return sources.size(); }
    /// Bytes of the pattern and the buffers (for the memory count).
    std::size_t memory_consumption() const;

  private:
    struct Peer
    {
      unsigned                 rank;
      std::vector<std::size_t> positions; ///< sending: local node indices; receiving: positions in needed
    };
    MPI_Comm                 comm;
    std::size_t              n_needed_nodes = 0;
    std::vector<Peer>        targets, sources;
    std::vector<std::size_t> self_local, self_needed; ///< this rank's own nodes among the needed ones
    mutable std::vector<std::vector<double>> send_buffers, receive_buffers;
    mutable std::vector<MPI_Request>         pending; ///< the requests of one exchange, sized once
  };
} // namespace myocem

#endif
