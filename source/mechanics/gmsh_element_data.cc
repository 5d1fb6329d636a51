#include <myocem/base/input_error.h>
#include <myocem/mechanics/gmsh_element_data.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>

namespace myocem::mechanics
{
  namespace
  {
    /// Line-numbered reading of an ASCII .msh file.
    class MshReader
    {
    public:
      explicit MshReader(const std::string &f)
        : file(f)
        , in(f)
      {
        if (!in)
          throw InputError(file + ": cannot be opened");
      }

      bool next(std::string &text)
      {
        if (!std::getline(in, text))
          return false;
        ++line;
        if (!text.empty() && text.back() == '\r')
          text.pop_back();
        return true;
      }

      std::string need(const char *what)
      {
        std::string text;
        if (!next(text))
          fail(std::string("ends where ") + what + " was expected");
        return text;
      }

      [[noreturn]] void fail(const std::string &message) const
      {
        throw InputError(file + ":" + std::to_string(line) + ": " + message);
      }

      const std::string file;

    private:
      std::ifstream in;
      unsigned      line = 0;
    };

    template <typename T>
    T parse(MshReader &reader, std::istringstream &s, const char *what)
    {
      T value;
      if (!(s >> value))
        reader.fail(std::string("expected ") + what);
      return value;
    }

    /// A line that holds one count (of nodes, elements, tags).
    long count(MshReader &reader, const char *what)
    {
      std::istringstream s(reader.need(what));
      return parse<long>(reader, s, what);
    }
  } // namespace

  ElementVectors read_gmsh_element_vectors(const std::string &msh_file, const std::string &view)
  {
    MshReader                                  reader(msh_file);
    std::unordered_map<long, dealii::Point<3>> nodes;
    std::map<long, dealii::Point<3>>           hex_centroids; // by element tag
    std::map<long, dealii::Tensor<1, 3>>       values;
    bool                                       found = false, format_seen = false;
    std::string                                text;
    while (reader.next(text))
      {
        if (text == "$MeshFormat")
          {
            std::istringstream s(reader.need("the format line"));
            const double       version = parse<double>(reader, s, "a version");
            const int          binary  = parse<int>(reader, s, "the file type");
            if (version < 2 || version >= 3 || binary != 0)
              reader.fail("element data are read from MSH 2.x ASCII files (Gmsh: File > Export, Version 2 ASCII)");
            format_seen = true;
          }
        else if (text == "$Nodes")
          {
            const long n = count(reader, "the node count");
            for (long i = 0; i < n; ++i)
              {
                std::istringstream l(reader.need("a node"));
                const long         tag = parse<long>(reader, l, "a node number");
                dealii::Point<3>   x;
                for (unsigned d = 0; d < 3; ++d)
                  x[d] = parse<double>(reader, l, "a coordinate");
                nodes[tag] = x;
              }
          }
        else if (text == "$Elements")
          {
            const long n = count(reader, "the element count");
            for (long i = 0; i < n; ++i)
              {
                std::istringstream l(reader.need("an element"));
                const long         tag = parse<long>(reader, l, "an element number");
                const int          type = parse<int>(reader, l, "an element type");
                const int          n_tags = parse<int>(reader, l, "the number of tags");
                for (int k = 0; k < n_tags; ++k)
                  parse<long>(reader, l, "a tag");
                if (type != 5) // 8-node hexahedron
                  continue;
                dealii::Point<3> c;
                for (unsigned v = 0; v < 8; ++v)
                  {
                    const long node = parse<long>(reader, l, "a node of the hexahedron");
                    const auto it   = nodes.find(node);
                    if (it == nodes.end())
                      reader.fail("hexahedron " + std::to_string(tag) + " refers to node " + std::to_string(node) +
                                  ", which $Nodes does not define");
                    c += it->second / 8.0;
                  }
                hex_centroids[tag] = c;
              }
          }
        else if (text == "$ElementData")
          {
            // String tags (the view's name first), real tags, integer tags
            // (time step, number of components, number of values), values.
            const long         n_strings = count(reader, "the number of string tags");
            std::string        name;
            for (long k = 0; k < n_strings; ++k)
              {
                std::string tag = reader.need("a string tag");
                if (k == 0)
                  name = tag.size() >= 2 && tag.front() == '"' && tag.back() == '"' ? tag.substr(1, tag.size() - 2) : tag;
              }
            const long n_reals = count(reader, "the number of real tags");
            for (long k = 0; k < n_reals; ++k)
              reader.need("a real tag");
            const long        n_ints = count(reader, "the number of integer tags");
            std::vector<long> integer_tags;
            for (long k = 0; k < n_ints; ++k)
              integer_tags.push_back(count(reader, "an integer tag"));
            if (integer_tags.size() < 3)
              reader.fail("$ElementData '" + name + "' needs 3 integer tags (time step, components, values)");
            const long n_components = integer_tags[1], n_values = integer_tags[2];
            const bool wanted       = name == view;
            if (wanted && n_components != 3)
              reader.fail("$ElementData '" + name + "' has " + std::to_string(n_components) +
                          " components; a fiber direction has 3");
            for (long i = 0; i < n_values; ++i)
              {
                const std::string  line = reader.need("an element value");
                if (!wanted)
                  continue;
                std::istringstream l(line);
                const long         tag = parse<long>(reader, l, "an element number");
                if (hex_centroids.find(tag) == hex_centroids.end())
                  reader.fail("element " + std::to_string(tag) + " of $ElementData '" + name +
                              "' is not a hexahedron of $Elements (which must come first)");
                dealii::Tensor<1, 3> a;
                for (unsigned d = 0; d < 3; ++d)
                  a[d] = parse<double>(reader, l, "3 components");
                if (!(a.norm() > 0))
                  reader.fail("the value of element " + std::to_string(tag) + " is zero, not a direction");
                values[tag] = a / a.norm();
              }
            found = found || wanted;
          }
      }
    if (!format_seen)
      throw InputError(msh_file + ": not a Gmsh file (no $MeshFormat)");
    if (!found)
      throw InputError(msh_file + ": has no $ElementData view called '" + view + "'");
    ElementVectors result;
    for (const auto &[tag, c] : hex_centroids)
      {
        const auto v = values.find(tag);
        if (v == values.end())
          throw InputError(msh_file + ": hexahedron " + std::to_string(tag) + " has no value in $ElementData '" +
                           view + "'");
        result.centroids.push_back(c);
        result.values.push_back(v->second);
      }
    result.order_by_x.resize(result.centroids.size());
    for (std::size_t i = 0; i < result.order_by_x.size(); ++i)
      result.order_by_x[i] = i;
    std::sort(result.order_by_x.begin(), result.order_by_x.end(),
              [&](auto a, auto b) { return result.centroids[a][0] < result.centroids[b][0]; });
    return result;
  }

  const dealii::Tensor<1, 3> &ElementVectors::at(const dealii::Point<3> &centroid, const double tolerance,
                                                 const std::string &file) const
  {
    auto first = std::lower_bound(order_by_x.begin(), order_by_x.end(), centroid[0] - tolerance,
                                  [&](std::size_t i, double x) { return centroids[i][0] < x; });
    for (; first != order_by_x.end() && centroids[*first][0] <= centroid[0] + tolerance; ++first)
      if (centroids[*first].distance(centroid) <= tolerance)
        return values[*first];
    std::ostringstream message;
    message << file << ": no hexahedron with its centroid at (" << centroid << ") cm in the element data";
    throw InputError(message.str());
  }
} // namespace myocem::mechanics
