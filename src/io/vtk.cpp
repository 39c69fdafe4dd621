#include "jampack/io/vtk.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "text.h"

#include <cmath>
#include <ostream>

namespace jampack {
namespace {

using io_detail::Dec17;

void CheckPacking(const Packing& packing, const std::string& path) {
  std::string why;
  if (!packing.IsValid(&why)) throw Error("cannot write " + path + ": " + why);
}

void CheckContacts(const Packing& packing, const std::vector<PairContact>& contacts, const std::string& path) {
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const PairContact& c = contacts[k];
    if (c.i >= packing.size() || c.j >= packing.size())
      throw Error("cannot write " + path + ": contact " + std::to_string(k) + " names a particle >= N = " +
                  std::to_string(packing.size()));
    if (!std::isfinite(c.normal_force) || !std::isfinite(c.overlap) || !c.branch.allFinite())
      throw Error("cannot write " + path + ": contact " + std::to_string(k) + " has a non-finite value");
  }
}

// "&", "<", ">", '"' escaped for an XML attribute value.
std::string XmlAttribute(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}

// One ASCII DataArray: values from get(k), k < count, `per_line` to a line.
template <class Get>
void DataArray(std::ostream& out, const char* type, const std::string& name, int components, std::size_t count,
               Get get) {
  out << "        <DataArray type=\"" << type << "\"";
  if (!name.empty()) out << " Name=\"" << name << "\"";
  if (components > 1) out << " NumberOfComponents=\"" << components << "\"";
  out << " format=\"ascii\">\n";
  for (std::size_t k = 0; k < count; ++k) out << "          " << get(k) << '\n';
  out << "        </DataArray>\n";
}

std::string Vec3Text(const Vec3& v) { return Dec17(v[0]) + ' ' + Dec17(v[1]) + ' ' + Dec17(v[2]); }

void Extra(std::ostream& out, const NamedArrays& extra) {
  for (const auto& named : extra) {
    const std::vector<double>& values = named.second;  // (no structured binding: lambdas capture it)
    DataArray(out, "Float64", named.first, 1, values.size(), [&](std::size_t k) { return Dec17(values[k]); });
  }
}

// The periodic cell as field data "cell_vectors": a, b, c (the columns of h) [m], so a viewer or a
// script can draw or unwrap a triclinic cell.
void Header(std::ostream& out, std::size_t points, std::size_t verts, std::size_t lines, const Box& box) {
  out << "<?xml version=\"1.0\"?>\n"
         "<!-- written by jampack; SI units (m, N) -->\n"
         "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
         "  <PolyData>\n"
         "    <FieldData>\n"
         "      <DataArray type=\"Float64\" Name=\"cell_vectors\" NumberOfTuples=\"3\" NumberOfComponents=\"3\" "
         "format=\"ascii\">\n       ";
  for (int c = 0; c < 3; ++c) out << ' ' << Vec3Text(box.h().col(c));
  out << "\n      </DataArray>\n    </FieldData>\n"
      << "    <Piece NumberOfPoints=\"" << points << "\" NumberOfVerts=\"" << verts << "\" NumberOfLines=\""
      << lines << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
}

void Footer(std::ostream& out) { out << "    </Piece>\n  </PolyData>\n</VTKFile>\n"; }

// Cells of `count` items with `size` consecutive points each (vertices: 1, lines: 2).
void Cells(std::ostream& out, const char* tag, std::size_t count, std::size_t size) {
  out << "      <" << tag << ">\n";
  DataArray(out, "Int64", "connectivity", 1, count * size, [](std::size_t k) { return std::to_string(k); });
  DataArray(out, "Int64", "offsets", 1, count, [&](std::size_t k) { return std::to_string((k + 1) * size); });
  out << "      </" << tag << ">\n";
}

}  // namespace

void WriteVtkParticles(const Packing& packing, const std::vector<PairContact>& contacts, const std::string& path,
                       const NamedArrays& extra, int rattler_min_contacts) {
  CheckPacking(packing, path);
  CheckContacts(packing, contacts, path);
  const std::size_t n = packing.size();
  CheckNamedArrays(extra, n, "particles", {"radius", "coordination", "rattler", "id"}, path);
  const std::vector<int> z = ContactCoordination(n, contacts);
  const std::vector<char> rattler = ContactRattlers(n, contacts, rattler_min_contacts);
  WriteFileAtomic(path, [&](std::ostream& out) {
    Header(out, n, n, 0, packing.box);
    out << "      <PointData Scalars=\"radius\">\n";
    DataArray(out, "Float64", "radius", 1, n, [&](std::size_t k) { return Dec17(packing.radius[k]); });
    DataArray(out, "Int32", "coordination", 1, n, [&](std::size_t k) { return std::to_string(z[k]); });
    DataArray(out, "UInt8", "rattler", 1, n, [&](std::size_t k) { return std::to_string(int(rattler[k])); });
    DataArray(out, "Int64", "id", 1, n, [](std::size_t k) { return std::to_string(k); });
    Extra(out, extra);
    out << "      </PointData>\n      <Points>\n";
    DataArray(out, "Float64", "", 3, n, [&](std::size_t k) { return Vec3Text(packing.box.Wrap(packing.position[k])); });
    out << "      </Points>\n";
    Cells(out, "Verts", n, 1);
    Footer(out);
  });
}

void WriteVtkContacts(const Packing& packing, const std::vector<PairContact>& contacts, const std::string& path,
                      const NamedArrays& extra) {
  CheckPacking(packing, path);
  CheckContacts(packing, contacts, path);
  const std::size_t m = contacts.size();
  CheckNamedArrays(extra, m, "contacts", {"force", "overlap", "i", "j"}, path);
  WriteFileAtomic(path, [&](std::ostream& out) {
    Header(out, 2 * m, 0, m, packing.box);
    out << "      <CellData Scalars=\"force\">\n";
    DataArray(out, "Float64", "force", 1, m, [&](std::size_t k) { return Dec17(contacts[k].normal_force); });
    DataArray(out, "Float64", "overlap", 1, m, [&](std::size_t k) { return Dec17(contacts[k].overlap); });
    DataArray(out, "Int64", "i", 1, m, [&](std::size_t k) { return std::to_string(contacts[k].i); });
    DataArray(out, "Int64", "j", 1, m, [&](std::size_t k) { return std::to_string(contacts[k].j); });
    Extra(out, extra);
    out << "      </CellData>\n      <Points>\n";
    DataArray(out, "Float64", "", 3, 2 * m, [&](std::size_t k) {
      const PairContact& c = contacts[k / 2];
      const Vec3 xi = packing.box.Wrap(packing.position[c.i]);
      return Vec3Text(k % 2 == 0 ? xi : Vec3(xi + c.branch));
    });
    out << "      </Points>\n";
    Cells(out, "Lines", m, 2);
    Footer(out);
  });
}

void WritePvd(const std::vector<PvdEntry>& entries, const std::string& path) {
  if (entries.empty()) throw Error("cannot write " + path + ": the collection has no datasets");
  for (std::size_t k = 0; k < entries.size(); ++k) {
    if (!std::isfinite(entries[k].time))
      throw Error("cannot write " + path + ": dataset " + std::to_string(k) + " has a non-finite time");
    if (entries[k].file.empty()) throw Error("cannot write " + path + ": dataset " + std::to_string(k) + " has no file");
  }
  WriteFileAtomic(path, [&](std::ostream& out) {
    out << "<?xml version=\"1.0\"?>\n"
           "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
           "  <Collection>\n";
    for (const PvdEntry& e : entries)
      out << "    <DataSet timestep=\"" << Dec17(e.time) << "\" group=\"\" part=\"0\" file=\""
          << XmlAttribute(e.file) << "\"/>\n";
    out << "  </Collection>\n</VTKFile>\n";
  });
}

}  // namespace jampack
