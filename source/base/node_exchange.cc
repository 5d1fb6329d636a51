#include <myocem/base/memory_bytes.h>
#include <myocem/base/node_exchange.h>

#include <deal.II/base/mpi.h>

#include <map>

namespace myocem
{
  namespace
  {
    // Not one of deal.II's internal tags; every exchange completes before
    // it returns, so consecutive exchanges cannot mix.
    constexpr int exchange_tag = 7301;
  } // namespace

  NodeExchange::NodeExchange(const std::vector<std::size_t>                 &needed,
                             const std::function<unsigned(std::size_t)>    &owner_of,
                             const std::function<std::size_t(std::size_t)> &local_index, const MPI_Comm c)
    : comm(c)
    , n_needed_nodes(needed.size())
  {
    const unsigned my_rank = dealii::Utilities::MPI::this_mpi_process(comm);
    // What this rank asks of each owner, and where the answers go.
    std::map<unsigned, std::vector<unsigned long long>> requests;
    std::map<unsigned, std::vector<std::size_t>>        positions;
    for (std::size_t k = 0; k < needed.size(); ++k)
      {
        const unsigned owner = owner_of(needed[k]);
        if (owner == my_rank)
          {
            self_local.push_back(local_index(needed[k]));
            self_needed.push_back(k);
            continue;
          }
        requests[owner].push_back(needed[k]);
        positions[owner].push_back(k);
      }
    for (auto &[rank, p] : positions)
      sources.push_back({rank, std::move(p)});
    // Who asks this rank for what: one consensus exchange at setup.
    const auto asked = dealii::Utilities::MPI::some_to_some(comm, requests);
    for (const auto &[rank, nodes] : asked)
      {
        Peer peer{rank, {}};
        for (const auto g : nodes)
          peer.positions.push_back(local_index(g));
        targets.push_back(std::move(peer));
      }
    // Sized for the three fields of the coupling, so that the memory count
    // holds from the start.
    send_buffers.resize(targets.size());
    for (std::size_t t = 0; t < targets.size(); ++t)
      send_buffers[t].resize(3 * targets[t].positions.size());
    receive_buffers.resize(sources.size());
    for (std::size_t s = 0; s < sources.size(); ++s)
      receive_buffers[s].resize(3 * sources[s].positions.size());
    pending.reserve(targets.size() + sources.size());
  }

  void NodeExchange::exchange(std::initializer_list<const std::vector<double> *> local,
                              std::initializer_list<std::vector<double> *>       needed) const
  {
    const std::size_t n_fields = local.size();
    for (auto *out : needed)
      out->resize(n_needed_nodes);
    pending.clear();
    for (std::size_t s = 0; s < sources.size(); ++s)
      {
        receive_buffers[s].resize(n_fields * sources[s].positions.size());
        pending.emplace_back();
        MPI_Irecv(receive_buffers[s].data(), int(receive_buffers[s].size()), MPI_DOUBLE, int(sources[s].rank),
                  exchange_tag, comm, &pending.back());
      }
    for (std::size_t t = 0; t < targets.size(); ++t)
      {
        auto &buffer = send_buffers[t];
        buffer.resize(n_fields * targets[t].positions.size());
        std::size_t k = 0;
        for (const auto *field : local)
          for (const auto i : targets[t].positions)
            buffer[k++] = (*field)[i];
        pending.emplace_back();
        MPI_Isend(buffer.data(), int(buffer.size()), MPI_DOUBLE, int(targets[t].rank), exchange_tag, comm,
                  &pending.back());
      }
    {
      auto in = local.begin();
      for (auto *out : needed)
        {
          for (std::size_t k = 0; k < self_local.size(); ++k)
            (*out)[self_needed[k]] = (**in)[self_local[k]];
          ++in;
        }
    }
    MPI_Waitall(int(pending.size()), pending.data(), MPI_STATUSES_IGNORE);
    for (std::size_t s = 0; s < sources.size(); ++s)
      {
        const auto       &p = sources[s].positions;
        std::size_t       f = 0;
        for (auto *out : needed)
          {
            for (std::size_t k = 0; k < p.size(); ++k)
              (*out)[p[k]] = receive_buffers[s][f * p.size() + k];
            ++f;
          }
      }
  }

  std::size_t NodeExchange::n_sent() const
  {
    std::size_t n = 0;
    for (const auto &t : targets)
      n += t.positions.size();
    return n;
  }

  std::size_t NodeExchange::memory_consumption() const
  {
    std::size_t bytes = sizeof(*this) + bytes_of(self_local) + bytes_of(self_needed) + bytes_of(send_buffers) +
                        bytes_of(receive_buffers);
    for (const auto *peers : {&targets, &sources})
      for (const auto &p : *peers)
        bytes += sizeof(Peer) + bytes_of(p.positions);
    return bytes;
  }
} // namespace myocem
