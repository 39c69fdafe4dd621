#include "jampack/io/formats.h"

#include "jampack/analysis/contact_forces.h"
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/state_file.h"
#include "text.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <ostream>
#include <unordered_map>

namespace jampack {
namespace {

using io_detail::Dec17;
using io_detail::LineReader;
using io_detail::ParseCount;
using io_detail::ParseFinite;
using io_detail::ParseInt;
using io_detail::Quote;
using io_detail::StripComment;
using io_detail::Tokens;
using io_detail::Trim;

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

void CheckExportable(const State& state, const std::string& path) {
  std::string why;
  if (!state.IsValid(&why)) throw Error("cannot write " + path + ": " + why);
  if (!io_detail::PlausibilityCheck::Plausible(state.packing, &why)) throw Error("cannot write " + path + ": " + why);
}

// meta[key] as text for one-line headers ("" if absent); falls back to meta.provenance[key].
std::string MetaText(const nlohmann::json& meta, const char* key) {
  const nlohmann::json* v = nullptr;
  if (meta.is_object() && meta.contains(key)) v = &meta[key];
  else if (meta.is_object() && meta.contains("provenance") && meta["provenance"].is_object() &&
           meta["provenance"].contains(key))
    v = &meta["provenance"][key];
  if (!v || v->is_null()) return "";
  std::string s = v->is_string() ? v->get<std::string>() : v->dump();
  // Keep it a single token that needs no quoting in either format.
  for (char& c : s)
    if (std::isspace(static_cast<unsigned char>(c)) || c == '"' || c == '\\' || c == '=') c = '_';
  return s;
}

// "version=0.1.0 seed=42" from whichever of the two meta has.
std::string ProvenanceText(const nlohmann::json& meta) {
  std::string s;
  for (const char* key : {"version", "seed"}) {
    const std::string v = MetaText(meta, key);
    if (v.empty()) continue;
    if (!s.empty()) s += ' ';
    s += std::string(key) + "=" + v;
  }
  return s;
}

// Inverse of ProvenanceText: puts version (string) and seed (integer when it is one) into meta.
void ParseProvenanceText(std::string_view text, nlohmann::json& meta) {
  for (std::string_view tok : Tokens(text)) {
    const std::size_t eq = tok.find('=');
    if (eq == std::string_view::npos) continue;
    const std::string key(tok.substr(0, eq)), value(tok.substr(eq + 1));
    if (key == "version") meta["version"] = value;
    if (key == "seed") {
      char* end = nullptr;
      const unsigned long long seed = std::strtoull(value.c_str(), &end, 10);
      if (!value.empty() && *end == '\0' && value[0] != '-') meta["seed"] = seed;
      else meta["seed"] = value;
    }
  }
}

nlohmann::json SourceMeta(const std::string& path, FileFormat f) {
  nlohmann::json meta = nlohmann::json::object();
  meta["source"] = {{"file", path}, {"format", FormatName(f)}};
  return meta;
}

// ---------------------------------------------------------------- extended XYZ

// key=value pairs of an extended-XYZ comment line; keys lower-cased, quotes removed.
std::map<std::string, std::string> ParseXyzComment(const LineReader& in, std::string_view s) {
  std::map<std::string, std::string> kv;
  std::size_t i = 0;
  auto blank = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (i < s.size()) {
    while (i < s.size() && blank(s[i])) ++i;
    if (i >= s.size()) break;
    const std::size_t k0 = i;
    while (i < s.size() && !blank(s[i]) && s[i] != '=') ++i;
    const std::string key = Lower(s.substr(k0, i - k0));
    std::string value = "T";  // a bare key means true
    if (i < s.size() && s[i] == '=') {
      ++i;
      value.clear();
      if (i < s.size() && s[i] == '"') {
        ++i;
        while (i < s.size() && s[i] != '"') {
          if (s[i] == '\\' && i + 1 < s.size()) ++i;
          value += s[i++];
        }
        if (i >= s.size()) in.Fail("unterminated quote in the value of " + key);
        ++i;
      } else {
        while (i < s.size() && !blank(s[i])) value += s[i++];
      }
    }
    kv[key] = value;
  }
  return kv;
}

}  // namespace

void WriteExtendedXyz(const State& state, const std::string& path) {
  CheckExportable(state, path);
  WriteFileAtomic(path, [&](std::ostream& out) {
    const Packing& p = state.packing;
    const Mat3& h = p.box.h();
    out << p.size() << '\n';
    std::string line = "Lattice=\"";
    for (int c = 0; c < 3; ++c)  // cell vectors a, b, c = columns of h, one after the other
      for (int r = 0; r < 3; ++r) line += (c || r ? " " : "") + Dec17(h(r, c));
    line += "\" Properties=species:S:1:pos:R:3:radius:R:1 pbc=\"T T T\"";
    const std::string prov = ProvenanceText(state.meta);
    if (!prov.empty()) line += " jampack=\"" + prov + "\"";
    out << line << '\n';
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3& x = p.position[i];
      out << "S " + Dec17(x[0]) + ' ' + Dec17(x[1]) + ' ' + Dec17(x[2]) + ' ' + Dec17(p.radius[i]) + '\n';
    }
  });
}

State ReadExtendedXyz(const std::string& path) {
  LineReader in(path, io_detail::ReadWholeFile(path));
  std::string_view line;
  if (!in.Next(&line)) in.FailAt(1, "empty file, expected the number of atoms");
  auto t = Tokens(line);
  if (t.size() != 1) in.Fail("first line must be the number of atoms, found " + Quote(line));
  const std::size_t n = ParseCount(in, t[0], "number of atoms");
  if (!in.Next(&line)) in.FailAt(2, "unexpected end of file, expected the comment line");
  const auto kv = ParseXyzComment(in, line);

  State state;
  state.meta = SourceMeta(path, FileFormat::kExtendedXyz);
  auto lattice = kv.find("lattice");
  if (lattice == kv.end()) in.Fail("no Lattice=\"...\" key: a periodic cell is required");
  t = Tokens(lattice->second);
  if (t.size() != 9) in.Fail("Lattice needs 9 numbers, found " + std::to_string(t.size()));
  Mat3 h;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) h(r, c) = ParseFinite(in, t[3 * c + r], "Lattice");
  state.packing.box = Box::FromMatrix(h);
  std::string why;
  if (!state.packing.box.IsValid(&why)) in.Fail(why);
  auto pbc = kv.find("pbc");
  if (pbc != kv.end() && Tokens(pbc->second) != std::vector<std::string_view>{"T", "T", "T"})
    in.Fail("only fully periodic cells are supported (pbc=\"" + pbc->second + "\")");
  auto prov = kv.find("jampack");
  if (prov != kv.end()) ParseProvenanceText(prov->second, state.meta);

  // Properties: name:type:count triples; find the columns of pos, radius and (optional) velo.
  auto props = kv.find("properties");
  if (props == kv.end()) in.Fail("no Properties=... key");
  std::vector<std::string> fields;
  for (std::size_t a = 0, b; a <= props->second.size(); a = b + 1) {
    b = props->second.find(':', a);
    if (b == std::string::npos) b = props->second.size();
    fields.push_back(props->second.substr(a, b - a));
  }
  if (fields.size() % 3 != 0) in.Fail("malformed Properties " + Quote(props->second));
  int ncols = 0, pos_col = -1, radius_col = -1, velo_col = -1;
  for (std::size_t f = 0; f < fields.size(); f += 3) {
    const std::string name = Lower(fields[f]), type = fields[f + 1];
    const std::int64_t count = ParseInt(in, fields[f + 2], "Properties count of " + name);
    if (count < 1 || count > 100) in.Fail("bad Properties count for " + name);
    if (type != "S" && type != "R" && type != "I" && type != "L")
      in.Fail("unknown Properties type " + Quote(type) + " for " + name);
    auto want = [&](int* col, int size) {
      if (type != "R" || count != size)
        in.Fail("property " + name + " must be R:" + std::to_string(size));
      *col = ncols;
    };
    if (name == "pos") want(&pos_col, 3);
    if (name == "radius") want(&radius_col, 1);
    if (name == "velo") want(&velo_col, 3);
    ncols += static_cast<int>(count);
  }
  if (pos_col < 0) in.Fail("Properties has no pos:R:3");
  if (radius_col < 0) in.Fail("Properties has no radius:R:1");

  io_detail::PlausibilityCheck plausible;
  Packing& p = state.packing;
  for (std::size_t i = 0; i < n; ++i) {
    if (!in.Next(&line))
      in.FailAt(in.line_number() + 1, "unexpected end of file after " + std::to_string(i) + " of " +
                                          std::to_string(n) + " atoms (truncated?)");
    t = Tokens(line);
    if (t.size() != std::size_t(ncols))
      in.Fail("atom " + std::to_string(i) + ": expected " + std::to_string(ncols) + " columns, found " +
              std::to_string(t.size()));
    const std::string who = " of atom " + std::to_string(i);
    const double r = ParseFinite(in, t[radius_col], "radius" + who);
    if (!(r > 0.0)) in.Fail("atom " + std::to_string(i) + ": radius must be > 0 (got " + std::string(t[radius_col]) + ")");
    plausible.Radius(in, r, "atom " + std::to_string(i));
    p.radius.push_back(r);
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = ParseFinite(in, t[pos_col + k], "position" + who);
    p.position.push_back(x);
    if (velo_col >= 0) {
      Vec3 v;
      for (int k = 0; k < 3; ++k) v[k] = ParseFinite(in, t[velo_col + k], "velocity" + who);
      state.velocity.push_back(v);
    }
  }
  while (in.Next(&line))
    if (!Trim(line).empty()) in.Fail("unexpected content after the " + std::to_string(n) +
                                     " atoms (multi-frame files are not supported)");
  if (!state.IsValid(&why)) throw Error(path + ": " + why);
  plausible.Finish(path, state.packing, 2);  // the Lattice is on the comment line
  return state;
}

// ---------------------------------------------------------------- LAMMPS data

void WriteLammpsData(const State& state, const std::string& path, double density_kg_m3) {
  CheckExportable(state, path);
  if (!std::isfinite(density_kg_m3) || !(density_kg_m3 > 0.0))
    throw Error("cannot write " + path + ": density must be finite and > 0 (got " + Dec17(density_kg_m3) + ")");
  const Mat3& h = state.packing.box.h();
  // LAMMPS cells have a along x and b in the xy plane: h must be upper triangular.
  if (h(1, 0) != 0.0 || h(2, 0) != 0.0 || h(2, 1) != 0.0)
    throw Error("cannot write " + path +
                ": LAMMPS needs an upper-triangular cell matrix (a along x, b in the xy plane)");
  WriteFileAtomic(path, [&](std::ostream& out) {
    const Packing& p = state.packing;
    const std::string prov = ProvenanceText(state.meta);
    out << "LAMMPS data file (atom_style sphere, units si) written by jampack"
        << (prov.empty() ? "" : " " + prov) << "\n\n";
    out << p.size() << " atoms\n1 atom types\n\n";
    out << "0 " << Dec17(h(0, 0)) << " xlo xhi\n";
    out << "0 " << Dec17(h(1, 1)) << " ylo yhi\n";
    out << "0 " << Dec17(h(2, 2)) << " zlo zhi\n";
    if (!p.box.IsOrthorhombic())
      out << Dec17(h(0, 1)) << ' ' << Dec17(h(0, 2)) << ' ' << Dec17(h(1, 2)) << " xy xz yz\n";
    out << "\nAtoms # sphere\n\n";
    const std::string density = Dec17(density_kg_m3);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3& x = p.position[i];
      out << std::to_string(i + 1) + " 1 " + Dec17(2.0 * p.radius[i]) + ' ' + density + ' ' + Dec17(x[0]) + ' ' +
                 Dec17(x[1]) + ' ' + Dec17(x[2]) + '\n';
    }
    if (!state.velocity.empty()) {
      out << "\nVelocities\n\n";
      for (std::size_t i = 0; i < p.size(); ++i) {
        const Vec3& v = state.velocity[i];
        const Vec3 w = state.angular_velocity.empty() ? Vec3::Zero() : state.angular_velocity[i];
        out << std::to_string(i + 1) + ' ' + Dec17(v[0]) + ' ' + Dec17(v[1]) + ' ' + Dec17(v[2]) + ' ' +
                   Dec17(w[0]) + ' ' + Dec17(w[1]) + ' ' + Dec17(w[2]) + '\n';
      }
    }
  });
}

namespace {
// A section header is a line (comment removed) that starts with a letter; data lines start
// with a number.
bool IsSectionHeader(std::string_view s) { return !s.empty() && std::isalpha(static_cast<unsigned char>(s[0])); }
}  // namespace

State ReadLammpsData(const std::string& path) {
  LineReader in(path, io_detail::ReadWholeFile(path));
  std::string_view line;
  if (!in.Next(&line)) in.FailAt(1, "empty file");  // line 1 is a free-form title
  State state;
  state.meta = SourceMeta(path, FileFormat::kLammpsData);
  state.meta["title"] = std::string(Trim(line));

  // Header: "<numbers> <keyword>" lines until the first section name.
  std::int64_t n = -1;
  double lo[3], hi[3], tilt[3] = {0, 0, 0};
  bool have[3] = {false, false, false};
  const char* const axis_kw[3] = {"xlo xhi", "ylo yhi", "zlo zhi"};
  std::string_view s;
  bool in_header = true;
  int box_line = 0;
  io_detail::PlausibilityCheck plausible;
  while (in_header && in.Next(&line)) {
    s = StripComment(line);
    if (s.empty()) continue;
    if (IsSectionHeader(s)) {
      in_header = false;
      break;
    }
    const auto t = Tokens(s);
    std::size_t k = 0;
    while (k < t.size() && !std::isalpha(static_cast<unsigned char>(t[k][0]))) ++k;
    std::string kw;
    for (std::size_t q = k; q < t.size(); ++q) kw += (q > k ? " " : "") + std::string(t[q]);
    if (kw == "atoms") {
      if (k != 1) in.Fail("malformed 'atoms' line");
      n = static_cast<std::int64_t>(ParseCount(in, t[0], "number of atoms"));
    } else if (kw == "xlo xhi" || kw == "ylo yhi" || kw == "zlo zhi") {
      const int a = kw[0] - 'x';
      if (k != 2) in.Fail("malformed '" + kw + "' line");
      lo[a] = ParseFinite(in, t[0], kw);
      hi[a] = ParseFinite(in, t[1], kw);
      if (!(hi[a] > lo[a])) in.Fail(kw + ": upper bound must exceed lower bound");
      have[a] = true;
      if (box_line == 0) box_line = in.line_number();
    } else if (kw == "xy xz yz") {
      if (k != 3) in.Fail("malformed 'xy xz yz' line");
      for (int q = 0; q < 3; ++q) tilt[q] = ParseFinite(in, t[q], "tilt factors");
    } else if (kw == "avec" || kw == "bvec" || kw == "cvec" || kw == "abc origin") {
      in.Fail("general triclinic cells (" + kw + ") are not supported");
    } else if (kw.empty() || k == 0) {
      in.Fail("malformed header line " + Quote(line));
    }
    // Other header keywords (atom types, bonds, ...) do not matter for spheres.
  }
  const int header_end = in.line_number();
  if (n < 0) in.FailAt(header_end, "header has no 'atoms' line");
  for (int a = 0; a < 3; ++a)
    if (!have[a]) in.FailAt(header_end, std::string("header has no '") + axis_kw[a] + "' line");
  Mat3 h = Mat3::Zero();
  h(0, 0) = hi[0] - lo[0];
  h(1, 1) = hi[1] - lo[1];
  h(2, 2) = hi[2] - lo[2];
  h(0, 1) = tilt[0];
  h(0, 2) = tilt[1];
  h(1, 2) = tilt[2];
  state.packing.box = Box::FromMatrix(h);

  // Sections. `s` holds the current section header (comment stripped), `line` the raw line.
  struct Atom {
    std::int64_t id;
    double radius;
    Vec3 x;
  };
  std::vector<Atom> atoms;
  std::unordered_map<std::int64_t, std::size_t> id_line;  // id -> line number, to catch duplicates
  std::vector<std::pair<std::int64_t, std::pair<Vec3, Vec3>>> velocities;  // id -> (v, w)
  bool have_atoms = false, have_omega = false;
  bool pending = !in_header;  // a section header is waiting in `line`
  // Reads the next non-blank data line of a section of `count` lines.
  auto next_data = [&](const std::string& section, std::int64_t done, std::int64_t count) {
    while (in.Next(&line)) {
      s = StripComment(line);
      if (s.empty()) continue;
      if (IsSectionHeader(s)) break;
      return Tokens(s);
    }
    in.Fail(section + " section has " + std::to_string(done) + " lines, but the header says " +
            std::to_string(count) + " atoms");
  };
  while (pending) {
    pending = false;
    const std::size_t hash = line.find('#');
    const std::string name(Trim(line.substr(0, hash)));
    const std::string style = hash == std::string_view::npos ? "" : std::string(Trim(line.substr(hash + 1)));
    if (name == "Atoms") {
      if (have_atoms) in.Fail("second Atoms section");
      have_atoms = true;
      if (!style.empty() && style != "sphere")
        in.Fail("atom style '" + style + "' is not supported (need atom_style sphere)");
      for (std::int64_t i = 0; i < n; ++i) {
        const auto t = next_data("Atoms", i, n);
        // id type diameter density x y z, optionally followed by image flags (ignored: the
        // geometry is periodic, so the wrapped position describes the same packing).
        if (t.size() != 7 && t.size() != 10)
          in.Fail("Atoms line needs 7 columns (id type diameter density x y z), found " + std::to_string(t.size()));
        Atom a;
        a.id = ParseInt(in, t[0], "atom id");
        if (a.id < 1) in.Fail("atom id must be positive (got " + std::string(t[0]) + ")");
        if (!id_line.emplace(a.id, in.line_number()).second)
          in.Fail("duplicate atom id " + std::to_string(a.id) + " (first on line " +
                  std::to_string(id_line[a.id]) + ")");
        ParseInt(in, t[1], "atom type");
        const double d = ParseFinite(in, t[2], "diameter of atom " + std::to_string(a.id));
        if (!(d > 0.0)) in.Fail("atom " + std::to_string(a.id) + ": diameter must be > 0 (got " + std::string(t[2]) + ")");
        a.radius = 0.5 * d;
        plausible.Radius(in, a.radius, "atom " + std::to_string(a.id));
        ParseFinite(in, t[3], "density of atom " + std::to_string(a.id));
        for (int k = 0; k < 3; ++k)
          a.x[k] = ParseFinite(in, t[4 + k], "position of atom " + std::to_string(a.id)) - lo[k];
        atoms.push_back(a);
      }
    } else if (name == "Velocities") {
      for (std::int64_t i = 0; i < n; ++i) {
        const auto t = next_data("Velocities", i, n);
        if (t.size() != 7 && t.size() != 4)
          in.Fail("Velocities line needs 7 columns (id vx vy vz wx wy wz), found " + std::to_string(t.size()));
        const std::int64_t id = ParseInt(in, t[0], "atom id");
        Vec3 v, w = Vec3::Zero();
        for (int k = 0; k < 3; ++k) v[k] = ParseFinite(in, t[1 + k], "velocity of atom " + std::to_string(id));
        if (t.size() == 7)
          for (int k = 0; k < 3; ++k) w[k] = ParseFinite(in, t[4 + k], "angular velocity of atom " + std::to_string(id));
        if (w != Vec3::Zero()) have_omega = true;
        velocities.push_back({id, {v, w}});
      }
    } else {
      // Masses, Pair Coeffs, Bonds, ...: not needed for a sphere packing; skip to the next section.
      while (in.Next(&line)) {
        s = StripComment(line);
        if (IsSectionHeader(s)) {
          pending = true;
          break;
        }
      }
      continue;
    }
    // After Atoms/Velocities only blank lines or another section may follow.
    while (in.Next(&line)) {
      s = StripComment(line);
      if (s.empty()) continue;
      if (!IsSectionHeader(s)) in.Fail("unexpected data line (more lines than the header's " + std::to_string(n) + " atoms?)");
      pending = true;
      break;
    }
  }
  if (!have_atoms) in.FailAt(in.line_number(), "no Atoms section");

  // Particles in the order of their ids.
  std::sort(atoms.begin(), atoms.end(), [](const Atom& a, const Atom& b) { return a.id < b.id; });
  std::unordered_map<std::int64_t, std::size_t> index;
  Packing& p = state.packing;
  for (const Atom& a : atoms) {
    index[a.id] = p.radius.size();
    p.radius.push_back(a.radius);
    p.position.push_back(a.x);
  }
  if (!velocities.empty()) {
    state.velocity.assign(p.size(), Vec3::Zero());
    if (have_omega) state.angular_velocity.assign(p.size(), Vec3::Zero());
    for (const auto& [id, vw] : velocities) {
      auto it = index.find(id);
      if (it == index.end()) throw Error(path + ": Velocities section names unknown atom id " + std::to_string(id));
      state.velocity[it->second] = vw.first;
      if (have_omega) state.angular_velocity[it->second] = vw.second;
    }
  }
  std::string why;
  if (!state.IsValid(&why)) throw Error(path + ": " + why);
  plausible.Finish(path, state.packing, box_line);
  return state;
}

// ---------------------------------------------------------------- x y z r table

namespace {
void WriteXyzrTable(const State& state, const std::string& path) {
  CheckExportable(state, path);
  const Box& box = state.packing.box;
  if (!box.IsOrthorhombic()) throw Error("cannot write " + path + ": x y z r tables need an orthorhombic box");
  WriteFileAtomic(path, [&](std::ostream& out) {
    const Packing& p = state.packing;
    const std::string prov = ProvenanceText(state.meta);
    out << "# jampack sphere table" << (prov.empty() ? "" : " " + prov) << '\n';
    out << "# box " << Dec17(box.h()(0, 0)) << ' ' << Dec17(box.h()(1, 1)) << ' ' << Dec17(box.h()(2, 2)) << '\n';
    out << "# x y z r\n";
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3& x = p.position[i];
      out << Dec17(x[0]) + ' ' + Dec17(x[1]) + ' ' + Dec17(x[2]) + ' ' + Dec17(p.radius[i]) + '\n';
    }
  });
}
}  // namespace

std::vector<double> ReadRadiiFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error("cannot open radii file " + path);
  std::vector<double> r;
  std::string line;
  for (int ln = 1; std::getline(in, line); ++ln) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::string tok, extra;
    if (!(ss >> tok)) continue;
    if (ss >> extra)
      throw Error(path + ":" + std::to_string(ln) + ": one radius per line expected, found also '" + extra + "'");
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(v) || !(v > 0.0))
      throw Error(path + ":" + std::to_string(ln) + ": radius '" + tok + "' must be a finite number > 0 [m]");
    if (!(v >= limits::kMinRadius && v <= limits::kMaxRadius)) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "' is outside the accepted range [%g, %g] m", limits::kMinRadius, limits::kMaxRadius);
      throw Error(path + ":" + std::to_string(ln) + ": radius '" + tok + buf);
    }
    r.push_back(v);
  }
  if (r.empty()) throw Error(path + ": no radii found");
  return r;
}

State ReadXyzrTable(const std::string& path, std::optional<Vec3> box_lengths) {
  LineReader in(path, io_detail::ReadWholeFile(path));
  State state;
  state.meta = SourceMeta(path, FileFormat::kXyzrTable);
  std::optional<Vec3> comment_box;
  int box_line = 0;
  io_detail::PlausibilityCheck plausible;
  std::string_view line;
  Packing& p = state.packing;
  while (in.Next(&line)) {
    const std::string_view trimmed = Trim(line);
    if (!trimmed.empty() && trimmed[0] == '#') {
      const auto t = Tokens(trimmed.substr(1));
      if (!t.empty() && t[0] == "box") {  // "# box Lx Ly Lz"
        if (t.size() != 4) in.Fail("'# box' comment needs three lengths Lx Ly Lz");
        Vec3 L;
        for (int k = 0; k < 3; ++k) L[k] = ParseFinite(in, t[1 + k], "box length");
        comment_box = L;
        box_line = in.line_number();
      }
      continue;
    }
    const std::string_view s = StripComment(line);
    if (s.empty()) continue;
    const auto t = Tokens(s);
    const std::string who = "sphere " + std::to_string(p.size());
    if (t.size() != 4) in.Fail(who + ": expected 4 columns (x y z r), found " + std::to_string(t.size()));
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = ParseFinite(in, t[k], "position of " + who);
    const double r = ParseFinite(in, t[3], "radius of " + who);
    if (!(r > 0.0)) in.Fail(who + ": radius must be > 0 (got " + std::string(t[3]) + ")");
    plausible.Radius(in, r, who);
    p.position.push_back(x);
    p.radius.push_back(r);
  }
  if (p.size() == 0) throw Error(path + ": no spheres in the table");
  // An explicit box from the caller wins over the file's comment.
  const std::optional<Vec3> L = box_lengths ? box_lengths : comment_box;
  if (!L) throw Error(path + ": no box: add a '# box Lx Ly Lz' comment or give the box lengths");
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite((*L)[k]) || !((*L)[k] > 0.0)) throw Error(path + ": box lengths must be finite and > 0");
  p.box = Box::Orthorhombic((*L)[0], (*L)[1], (*L)[2]);
  std::string why;
  if (!state.IsValid(&why)) throw Error(path + ": " + why);
  plausible.Finish(path, state.packing, box_lengths ? 0 : box_line, "box given on the command line");
  return state;
}

// ---------------------------------------------------------------- LAMMPS dump

void CheckNamedArrays(const NamedArrays& arrays, std::size_t count, const char* items,
                      const std::vector<std::string>& reserved, const std::string& path) {
  std::vector<std::string> seen = reserved;
  for (const auto& [name, values] : arrays) {
    const std::string head = "cannot write " + path + ": array '" + name + "' ";
    const bool word = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
      return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
    });
    if (!word) throw Error(head + "needs a name of letters, digits and '_'");
    if (std::find(seen.begin(), seen.end(), name) != seen.end())
      throw Error(head + "repeats the name of another array");
    seen.push_back(name);
    if (values.size() != count)
      throw Error(head + "has " + std::to_string(values.size()) + " values for " + std::to_string(count) + " " +
                  items);
    for (std::size_t k = 0; k < values.size(); ++k)
      if (!std::isfinite(values[k])) throw Error(head + "has a non-finite value at " + std::to_string(k));
  }
}

void WriteLammpsDump(const State& state, const std::string& path, const std::vector<PairContact>& contacts,
                     const NamedArrays& extra, std::int64_t timestep) {
  CheckExportable(state, path);
  const Packing& p = state.packing;
  if (!p.box.IsUpperTriangular())
    throw Error("cannot write " + path + ": LAMMPS dumps need an upper-triangular (LAMMPS-form) cell");
  CheckNamedArrays(extra, p.size(), "particles",
                   {"id", "type", "radius", "x", "y", "z", "coordination", "rattler"}, path);
  const std::vector<int> z = ContactCoordination(p.size(), contacts);
  const std::vector<char> rattler = ContactRattlers(p.size(), contacts);
  WriteFileAtomic(path, [&](std::ostream& out) {
    out << "ITEM: TIMESTEP\n" << timestep << "\nITEM: NUMBER OF ATOMS\n" << p.size();
    const Mat3& h = p.box.h();
    if (p.box.IsOrthorhombic()) {
      out << "\nITEM: BOX BOUNDS pp pp pp\n";
      for (int k = 0; k < 3; ++k) out << "0 " << Dec17(h(k, k)) << '\n';
    } else {
      // LAMMPS's triclinic bounds: the bounding box of the cell, then the tilt on each line.
      const double xy = h(0, 1), xz = h(0, 2), yz = h(1, 2);
      const double xlo = std::min({0.0, xy, xz, xy + xz}), xhi = h(0, 0) + std::max({0.0, xy, xz, xy + xz});
      out << "\nITEM: BOX BOUNDS xy xz yz pp pp pp\n"
          << Dec17(xlo) << ' ' << Dec17(xhi) << ' ' << Dec17(xy) << '\n'
          << Dec17(std::min(0.0, yz)) << ' ' << Dec17(h(1, 1) + std::max(0.0, yz)) << ' ' << Dec17(xz) << '\n'
          << "0 " << Dec17(h(2, 2)) << ' ' << Dec17(yz) << '\n';
    }
    out << "ITEM: ATOMS id type radius x y z coordination rattler";
    for (const auto& column : extra) out << ' ' << column.first;
    out << '\n';
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3 x = p.box.Wrap(p.position[i]);
      std::string line = std::to_string(i + 1) + " 1 " + Dec17(p.radius[i]) + ' ' + Dec17(x[0]) + ' ' + Dec17(x[1]) +
                         ' ' + Dec17(x[2]) + ' ' + std::to_string(z[i]) + ' ' + std::to_string(int(rattler[i]));
      for (const auto& column : extra) line += ' ' + Dec17(column.second[i]);
      out << line << '\n';
    }
  });
}

// ReadLammpsDump: src/io/lammps_import.cpp (one frame of the importer's reader).

// ---------------------------------------------------------------- dispatch

FileFormat FormatFromPath(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos || (slash != std::string::npos && dot < slash)
                              ? ""
                              : Lower(path.substr(dot + 1));
  if (ext == "jpk") return FileFormat::kNative;
  if (ext == "xyz" || ext == "extxyz") return FileFormat::kExtendedXyz;
  if (ext == "data" || ext == "lmp") return FileFormat::kLammpsData;
  if (ext == "txt" || ext == "dat" || ext == "xyzr") return FileFormat::kXyzrTable;
  if (ext == "dump" || ext == "lammpstrj") return FileFormat::kLammpsDump;
  throw Error("cannot tell the format of " + path +
              " from its extension (use .jpk, .xyz, .data/.lmp, .txt/.dat/.xyzr or .dump/.lammpstrj)");
}

std::string FormatName(FileFormat f) {
  switch (f) {
    case FileFormat::kNative: return "native";
    case FileFormat::kExtendedXyz: return "xyz";
    case FileFormat::kLammpsData: return "lammps-data";
    case FileFormat::kXyzrTable: return "xyzr";
    case FileFormat::kLammpsDump: return "lammps-dump";
  }
  return "unknown";
}

FileFormat ParseFormatName(const std::string& name) {
  const std::string s = Lower(name);
  if (s == "native" || s == "jpk") return FileFormat::kNative;
  if (s == "xyz" || s == "extxyz") return FileFormat::kExtendedXyz;
  if (s == "lammps-data" || s == "lammps") return FileFormat::kLammpsData;
  if (s == "xyzr") return FileFormat::kXyzrTable;
  if (s == "lammps-dump" || s == "dump") return FileFormat::kLammpsDump;
  throw Error("unknown format '" + name + "' (expected native, xyz, lammps-data, xyzr or lammps-dump)");
}

State ReadAnyState(const std::string& path) {
  // A native file is recognised by its magic line whatever its name.
  {
    std::ifstream f(path, std::ios::binary);
    char head[13] = {};
    if (!f) io_detail::ReadWholeFile(path);  // throws the "cannot open" error
    if (f.read(head, sizeof head) && std::string(head, sizeof head) == "jampack-state")
      return ReadStateFile(path);
  }
  const FileFormat f = FormatFromPath(path);
  switch (f) {
    case FileFormat::kNative: return ReadStateFile(path);
    case FileFormat::kExtendedXyz: return ReadExtendedXyz(path);
    case FileFormat::kLammpsData: return ReadLammpsData(path);
    case FileFormat::kXyzrTable: return ReadXyzrTable(path);
    case FileFormat::kLammpsDump: return ReadLammpsDump(path);
  }
  throw Error(path + ": unsupported format");
}

void WriteState(const State& state, const std::string& path, FileFormat format) {
  switch (format) {
    case FileFormat::kNative: return WriteStateFile(state, path);
    case FileFormat::kExtendedXyz: return WriteExtendedXyz(state, path);
    case FileFormat::kLammpsData: return WriteLammpsData(state, path);
    case FileFormat::kXyzrTable: return WriteXyzrTable(state, path);
    case FileFormat::kLammpsDump: return WriteLammpsDump(state, path, GeometricContacts(state.packing));
  }
  throw Error("cannot write " + path + ": unsupported format");
}

}  // namespace jampack
