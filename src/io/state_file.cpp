#include "jampack/io/state_file.h"

#include "jampack/core/error.h"
#include "jampack/io/atomic_file.h"
#include "text.h"

#include <algorithm>
#include <cmath>
#include <ostream>

namespace jampack {
namespace {

using io_detail::LineReader;
using io_detail::ParseCount;
using io_detail::ParseFinite;
using io_detail::ParseInt;
using io_detail::Quote;
using io_detail::Tokens;

const char* const kMagic = "jampack-state";
const char* const kLawColumns[] = {"shear_modulus", "poisson", "density", "friction", "epsilon", "alpha"};
const char* const kContactColumns[] = {"i", "j", "sx", "sy", "sz", "fn", "tx", "ty", "tz"};

// Optional per-particle column groups, in the order they are written.
struct Group {
  const char* names[3];
  std::vector<Vec3> State::*field;
};
const Group kGroups[] = {{{"vx", "vy", "vz"}, &State::velocity},
                         {{"wx", "wy", "wz"}, &State::angular_velocity},
                         {{"rx", "ry", "rz"}, &State::rotation}};

void AppendHex(std::string& s, double v) {
  s += ' ';
  s += io_detail::HexDouble(v);
}
void AppendHex(std::string& s, const Vec3& v) {
  for (int k = 0; k < 3; ++k) AppendHex(s, v[k]);
}

// Refuse to write what the reader would reject, so every file we write can be read back.
void CheckWritable(const State& state, const std::string& path) {
  std::string why;
  if (!state.IsValid(&why)) throw Error("cannot write " + path + ": " + why);
  if (!io_detail::PlausibilityCheck::Plausible(state.packing, &why)) throw Error("cannot write " + path + ": " + why);
  if (!state.meta.is_object()) throw Error("cannot write " + path + ": meta must be a JSON object");
  for (std::size_t c = 0; c < state.contacts.size(); ++c) {
    const Contact& k = state.contacts[c];
    if (!AllFinite(k.shift) || !AllFinite(k.tangential) || !std::isfinite(k.normal_force))
      throw Error("cannot write " + path + ": contact " + std::to_string(c) + " has a non-finite value");
  }
}

// Reads the next line or fails with "unexpected end of file, expected <what>".
std::string_view NextLine(LineReader& in, const std::string& expected) {
  std::string_view line;
  if (!in.Next(&line)) in.FailAt(in.line_number() + 1, "unexpected end of file (truncated?), expected " + expected);
  return line;
}

Vec3 ParseVec(const LineReader& in, const std::vector<std::string_view>& t, std::size_t at,
              const std::string& what) {
  return Vec3(ParseFinite(in, t[at], what), ParseFinite(in, t[at + 1], what), ParseFinite(in, t[at + 2], what));
}

}  // namespace

void WriteStateFile(const State& state, const std::string& path) {
  CheckWritable(state, path);
  WriteFileAtomic(path, [&](std::ostream& out) {
    const Packing& p = state.packing;
    const std::size_t n = p.size();
    out << kMagic << ' ' << kStateFormatVersion << '\n';
    // dump() escapes control characters, so the JSON stays on one line.
    out << "meta " << state.meta.dump() << '\n';
    std::string line = "law";
    if (state.law) {
      const ContactLaw& l = *state.law;
      line += std::string(" ") + l.KindName();
      for (double v : {l.material.shear_modulus, l.material.poisson, l.material.density, l.material.friction,
                       l.epsilon, l.alpha})
        AppendHex(line, v);
    } else {
      line += " none";
    }
    out << line << '\n';
    line = "box";
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) AppendHex(line, p.box.h()(r, c));
    out << line << '\n';
    line = "particles " + std::to_string(n) + " radius x y z";
    for (const Group& g : kGroups)
      if (!(state.*g.field).empty())
        for (const char* name : g.names) line += std::string(" ") + name;
    out << line << '\n';
    for (std::size_t i = 0; i < n; ++i) {
      line.clear();
      line += io_detail::HexDouble(p.radius[i]);
      AppendHex(line, p.position[i]);
      for (const Group& g : kGroups)
        if (!(state.*g.field).empty()) AppendHex(line, (state.*g.field)[i]);
      line += '\n';
      out << line;
    }
    line = "contacts " + std::to_string(state.contacts.size());
    for (const char* name : kContactColumns) line += std::string(" ") + name;
    out << line << '\n';
    for (const Contact& k : state.contacts) {
      line = std::to_string(k.i) + ' ' + std::to_string(k.j);
      AppendHex(line, k.shift);
      AppendHex(line, k.normal_force);
      AppendHex(line, k.tangential);
      line += '\n';
      out << line;
    }
    out << "end\n";
  });
}

State ReadStateFile(const std::string& path) {
  LineReader in(path, io_detail::ReadWholeFile(path), /*hint_truncation=*/true);
  State state;
  const std::string magic_line = std::string(kMagic) + " " + std::to_string(kStateFormatVersion);

  // Magic and version.
  std::string_view line = NextLine(in, "'" + magic_line + "'");
  auto t = Tokens(line);
  if (t.empty() || t[0] != kMagic)
    in.Fail("not a jampack state file (first line should be '" + magic_line + "', found " + Quote(line) + ")");
  if (t.size() != 2) in.Fail("malformed header, expected '" + magic_line + "'");
  const std::int64_t version = ParseInt(in, t[1], "format version");
  if (version != kStateFormatVersion && version != 1)
    in.Fail("unsupported state file version " + std::to_string(version) + " (this build reads versions 1 and " +
            std::to_string(kStateFormatVersion) + ")");

  // Meta: the rest of the line is JSON.
  line = NextLine(in, "the 'meta' line");
  if (line.substr(0, 5) != "meta " && line != "meta") in.Fail("expected the 'meta' line, found " + Quote(line));
  try {
    const std::string_view js = line.substr(std::min<std::size_t>(5, line.size()));
    state.meta = nlohmann::json::parse(js.begin(), js.end());
  } catch (const nlohmann::json::exception& e) {
    in.Fail(std::string("malformed meta JSON: ") + e.what());
  }
  if (!state.meta.is_object()) in.Fail("meta must be a JSON object");

  // Law (version 2): "law none" or "law KIND G NU RHO MU EPSILON ALPHA".
  if (version >= 2) {
    line = NextLine(in, "the 'law' line");
    t = Tokens(line);
    if (t.empty() || t[0] != "law") in.Fail("expected the 'law' line, found " + Quote(line));
    if (t.size() == 2 && t[1] == "none") {
      // no law recorded
    } else {
      if (t.size() != 2 + std::size(kLawColumns))
        in.Fail("'law' needs 'none' or a kind (hertz or harmonic) and 6 numbers (G nu density mu epsilon alpha), found " +
                std::to_string(t.size() - 1) + " fields");
      ContactLaw l;
      if (t[1] == "hertz")
        l.kind = ContactLaw::kHertz;
      else if (t[1] == "harmonic")
        l.kind = ContactLaw::kHarmonic;
      else
        in.Fail("unknown law " + Quote(t[1]) + " (hertz, harmonic or none)");
      double v[std::size(kLawColumns)];
      for (std::size_t c = 0; c < std::size(kLawColumns); ++c)
        v[c] = ParseFinite(in, t[2 + c], std::string("law ") + kLawColumns[c]);
      l.material.shear_modulus = v[0];
      l.material.poisson = v[1];
      l.material.density = v[2];
      l.material.friction = v[3];
      l.epsilon = v[4];
      l.alpha = v[5];
      std::string law_why;
      if (!l.IsValid(&law_why)) in.Fail(law_why);
      state.law = l;
    }
  }

  // Box: 9 numbers, row-major.
  line = NextLine(in, "the 'box' line");
  t = Tokens(line);
  if (t.empty() || t[0] != "box") in.Fail("expected the 'box' line, found " + Quote(line));
  if (t.size() != 10) in.Fail("box needs 9 numbers, found " + std::to_string(t.size() - 1));
  Mat3 h;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) h(r, c) = ParseFinite(in, t[1 + 3 * r + c], "box matrix");
  state.packing.box = Box::FromMatrix(h);
  std::string why;
  if (!state.packing.box.IsValid(&why)) in.Fail(why);
  const int box_line = in.line_number();
  io_detail::PlausibilityCheck plausible;

  // Particles header: count and columns.
  line = NextLine(in, "the 'particles' line");
  t = Tokens(line);
  if (t.empty() || t[0] != "particles") in.Fail("expected the 'particles' line, found " + Quote(line));
  if (t.size() < 6) in.Fail("'particles' line needs a count and the columns radius x y z");
  const std::size_t n = ParseCount(in, t[1], "particle count");
  if (t[2] != "radius" || t[3] != "x" || t[4] != "y" || t[5] != "z")
    in.Fail("particle columns must start with 'radius x y z'");
  std::vector<const Group*> groups;  // optional groups in file order
  for (std::size_t c = 6; c < t.size(); c += 3) {
    const Group* found = nullptr;
    for (const Group& g : kGroups)
      if (t[c] == g.names[0]) found = &g;
    if (!found) in.Fail("unknown particle column " + Quote(t[c]));
    if (c + 3 > t.size() || t[c + 1] != found->names[1] || t[c + 2] != found->names[2])
      in.Fail(std::string("column ") + found->names[0] + " must be followed by " + found->names[1] + " " +
              found->names[2]);
    if (std::find(groups.begin(), groups.end(), found) != groups.end())
      in.Fail("column group " + std::string(found->names[0]) + " given twice");
    groups.push_back(found);
  }
  const std::size_t ncols = t.size() - 2;

  // Particle lines. Do not trust the count for reserve() beyond what the file could hold.
  Packing& p = state.packing;
  const std::size_t cap = std::min<std::size_t>(n, 1u << 20);
  p.radius.reserve(cap);
  p.position.reserve(cap);
  for (const Group* g : groups) (state.*g->field).reserve(cap);
  for (std::size_t i = 0; i < n; ++i) {
    line = NextLine(in, std::to_string(n) + " particle lines (found " + std::to_string(i) + ")");
    t = Tokens(line);
    if (t.size() != ncols) {
      if (!t.empty() && t[0] == "contacts")
        in.Fail("found " + std::to_string(i) + " particle lines, but the header says " + std::to_string(n));
      in.Fail("particle " + std::to_string(i) + ": expected " + std::to_string(ncols) + " values, found " +
              std::to_string(t.size()));
    }
    const std::string who = "particle " + std::to_string(i);
    const double r = ParseFinite(in, t[0], "radius of " + who);
    if (!(r > 0.0)) in.Fail(who + ": radius must be > 0 (got " + std::string(t[0]) + ")");
    plausible.Radius(in, r, who);
    p.radius.push_back(r);
    p.position.push_back(ParseVec(in, t, 1, "position of " + who));
    for (std::size_t g = 0; g < groups.size(); ++g)
      (state.*groups[g]->field).push_back(ParseVec(in, t, 4 + 3 * g, groups[g]->names[0] + (" of " + who)));
  }

  // Contacts.
  line = NextLine(in, "the 'contacts' line");
  t = Tokens(line);
  if (t.empty() || t[0] != "contacts") {
    if (t.size() == ncols) in.Fail("more particle lines than the header's " + std::to_string(n));
    in.Fail("expected the 'contacts' line, found " + Quote(line));
  }
  bool columns_ok = t.size() == 2 + std::size(kContactColumns);
  for (std::size_t c = 0; columns_ok && c < std::size(kContactColumns); ++c) columns_ok = t[2 + c] == kContactColumns[c];
  if (t.size() < 2) in.Fail("'contacts' line needs a count");
  const std::size_t m = ParseCount(in, t[1], "contact count");
  if (!columns_ok) in.Fail("contact columns must be 'i j sx sy sz fn tx ty tz'");
  state.contacts.reserve(std::min<std::size_t>(m, 1u << 20));
  for (std::size_t c = 0; c < m; ++c) {
    line = NextLine(in, std::to_string(m) + " contact lines (found " + std::to_string(c) + ")");
    t = Tokens(line);
    if (t.size() != std::size(kContactColumns)) {
      if (!t.empty() && t[0] == "end")
        in.Fail("found " + std::to_string(c) + " contact lines, but the header says " + std::to_string(m));
      in.Fail("contact " + std::to_string(c) + ": expected 9 values, found " + std::to_string(t.size()));
    }
    const std::string who = "contact " + std::to_string(c);
    Contact k;
    k.i = ParseInt(in, t[0], "i of " + who);
    k.j = ParseInt(in, t[1], "j of " + who);
    if (k.i < 0 || k.j < 0 || k.i >= Index(n) || k.j >= Index(n) || k.i == k.j)
      in.Fail(who + " joins invalid particles " + std::string(t[0]) + " and " + std::string(t[1]));
    k.shift = ParseVec(in, t, 2, "shift of " + who);
    k.normal_force = ParseFinite(in, t[5], "fn of " + who);
    k.tangential = ParseVec(in, t, 6, "tangential of " + who);
    state.contacts.push_back(k);
  }

  // End marker: proves the file is complete. It must be newline-terminated and the last line.
  bool terminated = false;
  if (!in.Next(&line, &terminated))
    in.FailAt(in.line_number() + 1, "unexpected end of file (truncated?), expected 'end'");
  if (Tokens(line).size() == std::size(kContactColumns))
    in.Fail("more contact lines than the header's " + std::to_string(m));
  if (line != "end") in.Fail("expected 'end', found " + Quote(line));
  if (!terminated) in.FailAt(in.line_number(), "'end' line is not newline-terminated (truncated?)");
  if (!in.AtEnd()) in.FailAt(in.line_number() + 1, "trailing garbage after 'end'");

  if (!state.IsValid(&why)) throw Error(path + ": " + why);
  plausible.Finish(path, state.packing, box_line);
  return state;
}

}  // namespace jampack
