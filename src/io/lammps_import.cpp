// LAMMPS text dumps (per-atom `dump custom`, per-pair `dump local`) into States; see
// io/lammps_import.h. Both kinds share one frame scanner: pass 1 reads every frame's header and
// counts its rows (truncation), pass 2 parses the rows of the one frame wanted.
#include "jampack/io/lammps_import.h"

#include "jampack/core/error.h"
#include "jampack/io/formats.h"
#include "text.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <tuple>
#include <unordered_map>

namespace jampack {
namespace {

using io_detail::LineReader;
using io_detail::ParseCount;
using io_detail::ParseFinite;
using io_detail::ParseInt;
using io_detail::Quote;
using io_detail::Tokens;
using io_detail::Trim;

// The two kinds of LAMMPS text dump: per-atom rows and per-entry (local) rows.
struct DumpKind {
  const char* count_item;    // "NUMBER OF ATOMS"
  const char* columns_item;  // "ATOMS"
  const char* rows;          // "atom" (for messages)
};
constexpr DumpKind kAtoms{"NUMBER OF ATOMS", "ATOMS", "atom"};
constexpr DumpKind kEntries{"NUMBER OF ENTRIES", "ENTRIES", "entry"};

struct FrameHead {
  int first_line = 0;            // the frame's first ITEM line
  std::int64_t timestep = 0;
  std::size_t n = 0;             // rows announced
  std::size_t found = 0;         // rows present (< n: truncated)
  bool header_cut = false;       // the file ends inside the header
  double lo[3] = {0, 0, 0}, len[3] = {0, 0, 0};
  double tilt[3] = {0, 0, 0};    // xy, xz, yz (triclinic boxes)
  std::vector<std::string> columns;
  int columns_line = 0;
  std::string units;             // ITEM: UNITS, "" if absent
  int units_line = 0;
  bool Complete() const { return !header_cut && found == n; }
};

// A LineReader with one line of push-back (the ITEM line that ends a truncated frame). Pushing
// back the line just read keeps the reader's line number right for the next error message.
class Cursor {
 public:
  explicit Cursor(LineReader& in) : in_(in) {}
  bool Next(std::string_view* line) {
    if (back_) {
      *line = *back_;
      back_.reset();
      return true;
    }
    return in_.Next(line);
  }
  void PushBack(std::string_view line) { back_ = line; }
  LineReader& in() { return in_; }

 private:
  LineReader& in_;
  std::optional<std::string_view> back_;
};

bool IsItem(std::string_view line) { return Trim(line).substr(0, 5) == "ITEM:"; }

// Reads one frame header; returns false at the end of the file before the frame starts. An end
// of file inside the header of any frame but the first marks it header_cut (the first frame's is
// an Error: the file is not a dump).
bool ReadHead(Cursor& cur, const DumpKind& kind, bool first, FrameHead* h) {
  LineReader& in = cur.in();
  std::string_view line;
  bool got;
  while ((got = cur.Next(&line)) && Trim(line).empty()) {
  }
  if (!got) return false;
  h->first_line = in.line_number();
  bool cut = false;
  // The next line, or (at the end of the file) cut = true / an Error in the first frame.
  auto next = [&](const std::string& what) {
    if (cur.Next(&line)) return true;
    if (first) in.FailAt(in.line_number() + 1, "unexpected end of file, expected " + what);
    cut = true;
    return false;
  };
  auto item = [&](const std::string& name, bool have_line) {
    const std::string want = "ITEM: " + name;
    if (!have_line && !next("'" + want + "'")) return false;
    if (Trim(line).substr(0, want.size()) != want) in.Fail("expected '" + want + "', found " + Quote(line));
    return true;
  };
  auto single = [&](const std::string& what) {
    const auto t = Tokens(line);
    if (t.size() != 1) in.Fail(what + " must be one value, found " + Quote(line));
    return t[0];
  };
  bool have = true;  // `line` holds the frame's first ITEM line
  for (const char* optional_item : {"UNITS", "TIME"}) {
    if (Trim(line) != std::string("ITEM: ") + optional_item) continue;
    if (!next(std::string("the ") + optional_item + " value")) break;
    if (optional_item[0] == 'U') h->units = std::string(single("the unit style")), h->units_line = in.line_number();
    have = next("'ITEM: TIMESTEP'");
    if (!have) break;
  }
  if (cut || !item("TIMESTEP", have) || !next("the timestep")) return h->header_cut = true;
  const auto ts = Tokens(line);
  if (ts.size() != 1) in.Fail("the timestep must be one integer, found " + Quote(line));
  h->timestep = ParseInt(in, ts[0], "timestep");
  if (!item(kind.count_item, false) || !next(std::string("the ") + kind.count_item)) return h->header_cut = true;
  const auto tn = Tokens(line);
  if (tn.size() != 1) in.Fail(std::string("the ") + kind.count_item + " must be one integer, found " + Quote(line));
  h->n = ParseCount(in, tn[0], std::string(kind.count_item));
  if (!item("BOX BOUNDS", false)) return h->header_cut = true;
  std::vector<std::string_view> flags = Tokens(Trim(line).substr(std::string("ITEM: BOX BOUNDS").size()));
  const bool tilted = flags.size() >= 3 && flags[0] == "xy" && flags[1] == "xz" && flags[2] == "yz";
  if (tilted) flags.erase(flags.begin(), flags.begin() + 3);
  if (!flags.empty() && flags != std::vector<std::string_view>{"pp", "pp", "pp"}) {
    std::string f;
    for (auto s : flags) f += (f.empty() ? "" : " ") + std::string(s);
    in.Fail("boundary '" + f + "': only fully periodic boxes (pp pp pp) are supported");
  }
  for (int k = 0; k < 3; ++k) {
    if (!next("the box bounds")) return h->header_cut = true;
    const auto t = Tokens(line);
    if (t.size() != (tilted ? 3u : 2u))
      in.Fail(std::string("box bounds need ") + (tilted ? "three numbers (lo hi tilt)" : "two numbers (lo hi)") +
              ", found " + Quote(line));
    h->lo[k] = ParseFinite(in, t[0], "box bound");
    h->len[k] = ParseFinite(in, t[1], "box bound") - h->lo[k];
    if (tilted) h->tilt[k] = ParseFinite(in, t[2], "box tilt");
    // A triclinic dump gives the bounding box of the cell (LAMMPS Howto triclinic): the cell's
    // own lo and length follow from the tilts (x from all three lines, y from yz).
    if (tilted && k == 2) {
      const double xy = h->tilt[0], xz = h->tilt[1], yz = h->tilt[2];
      h->lo[0] -= std::min({0.0, xy, xz, xy + xz});
      h->len[0] -= std::max({0.0, xy, xz, xy + xz}) - std::min({0.0, xy, xz, xy + xz});
      h->lo[1] -= std::min(0.0, yz);
      h->len[1] -= std::max(0.0, yz) - std::min(0.0, yz);
      for (int a = 0; a < 3; ++a)
        if (!(h->len[a] > 0.0)) in.Fail("box bounds: the triclinic cell has no positive extent along " + std::string(1, char('x' + a)));
    }
    if (!(h->len[k] > 0.0)) in.Fail("box bounds: upper bound must exceed lower bound");
  }
  if (!item(kind.columns_item, false)) return h->header_cut = true;
  h->columns_line = in.line_number();
  for (auto c : Tokens(Trim(line).substr(std::string("ITEM: ").size() + std::string(kind.columns_item).size())))
    h->columns.emplace_back(c);
  return true;
}

// Pass 1: all frame headers, rows counted. `check` validates each frame's columns (at the
// columns line). Stops after `max_frames` frames if nonzero.
template <class Check>
std::vector<FrameHead> ScanFrames(LineReader& in, const DumpKind& kind, Check check, std::size_t max_frames = 0) {
  Cursor cur(in);
  std::vector<FrameHead> frames;
  while (max_frames == 0 || frames.size() < max_frames) {
    FrameHead h;
    if (!ReadHead(cur, kind, frames.empty(), &h)) break;
    if (!h.header_cut) {
      check(in, h.columns);
      std::string_view line;
      while (h.found < h.n && cur.Next(&line)) {
        if (IsItem(line)) {
          cur.PushBack(line);
          break;
        }
        ++h.found;
      }
    }
    frames.push_back(std::move(h));
    if (frames.back().header_cut) break;
  }
  return frames;
}

// "frame 2 (timestep 2000, line 41) is truncated: 37 of 100 atom lines (63 missing)".
std::string TruncationText(const FrameHead& h, std::size_t index, const DumpKind& kind) {
  std::string s = "frame " + std::to_string(index) + " (line " + std::to_string(h.first_line);
  if (h.header_cut) return s + ") is truncated inside its header";
  return s + ", timestep " + std::to_string(h.timestep) + ") is truncated: " + std::to_string(h.found) + " of " +
         std::to_string(h.n) + " " + kind.rows + " lines (" + std::to_string(h.n - h.found) + " missing)";
}

// A new reader on the same text, positioned after line `line`.
LineReader ReaderAt(const std::string& path, const std::string& text, int line) {
  LineReader in(path, text);
  std::string_view s;
  while (in.line_number() < line && in.Next(&s)) {
  }
  return in;
}

// ------------------------------------------------------------------ per-atom dump

struct AtomColumns {
  int id = -1, type = -1, radius = -1;
  double radius_factor = 1.0;
  int pos[3] = {-1, -1, -1};
  bool scaled = false;
  int v[3] = {-1, -1, -1}, w[3] = {-1, -1, -1}, f[3] = {-1, -1, -1};
  std::vector<std::string> ignored;
};

int Find(const std::vector<std::string>& cols, const std::string& name) {
  const auto it = std::find(cols.begin(), cols.end(), name);
  return it == cols.end() ? -1 : int(it - cols.begin());
}

// Three columns prefix+x|y|z+suffix ("vx", "omegax", "xu"); false unless all three exist. A
// partial set is an Error naming the missing one.
bool FindTriple(const LineReader& in, const std::vector<std::string>& cols, const std::string& prefix,
                const std::string& suffix, int out[3]) {
  int found = 0;
  for (int k = 0; k < 3; ++k) found += (out[k] = Find(cols, prefix + char('x' + k) + suffix)) >= 0;
  if (found == 0 || found == 3) return found == 3;
  for (int k = 0; k < 3; ++k)
    if (out[k] < 0)
      in.Fail("the ATOMS columns have no '" + prefix + char('x' + k) + suffix + "' (but have the other components)");
  return false;
}

AtomColumns MapAtomColumns(const LineReader& in, const std::vector<std::string>& cols) {
  AtomColumns c;
  c.id = Find(cols, "id");
  c.type = Find(cols, "type");
  if ((c.radius = Find(cols, "radius")) < 0 && (c.radius = Find(cols, "diameter")) >= 0) c.radius_factor = 0.5;
  // Positions: wrapped, unwrapped, scaled, scaled unwrapped; the first complete set.
  const char* kinds[4] = {"", "u", "s", "su"};
  bool have_pos = false;
  for (int k = 0; k < 4 && !have_pos; ++k) {
    int p[3];
    int found = 0;
    for (int a = 0; a < 3; ++a) found += (p[a] = Find(cols, std::string(1, char('x' + a)) + kinds[k])) >= 0;
    if (found == 3) {
      have_pos = true, c.scaled = k >= 2;
      std::copy(p, p + 3, c.pos);
    }
  }
  if (c.id < 0) in.Fail("the ATOMS columns have no 'id'");
  if (!have_pos) {
    for (int a = 0; a < 3; ++a)
      if (Find(cols, std::string(1, char('x' + a))) < 0 && Find(cols, std::string(1, char('x' + a)) + "u") < 0 &&
          Find(cols, std::string(1, char('x' + a)) + "s") < 0)
        in.Fail(std::string("the ATOMS columns have no '") + char('x' + a) + "' (positions: x y z, xu yu zu, xs ys zs or xsu ysu zsu)");
    in.Fail("the ATOMS columns mix position kinds (positions: x y z, xu yu zu, xs ys zs or xsu ysu zsu)");
  }
  if (c.radius < 0) in.Fail("the ATOMS columns have no 'radius' (or 'diameter')");
  if (!FindTriple(in, cols, "v", "", c.v)) c.v[0] = -1;
  if (!FindTriple(in, cols, "omega", "", c.w)) c.w[0] = -1;
  if (!FindTriple(in, cols, "f", "", c.f)) c.f[0] = -1;
  std::vector<int> used = {c.id, c.type, c.radius};
  for (const int* g : {c.pos, c.v, c.w, c.f})
    if (g[0] >= 0) used.insert(used.end(), g, g + 3);
  for (std::size_t k = 0; k < cols.size(); ++k)
    if (std::find(used.begin(), used.end(), int(k)) == used.end()) c.ignored.push_back(cols[k]);
  return c;
}

LammpsUnits UnitsFor(const LineReader& in, const FrameHead& h, const std::optional<std::string>& wanted) {
  if (!h.units.empty() && wanted && *wanted != h.units)
    in.FailAt(h.units_line, "the dump says units '" + h.units + "' but units '" + *wanted + "' were asked for");
  const std::string style = wanted ? *wanted : h.units.empty() ? "si" : h.units;
  try {
    return LammpsUnitStyle(style);
  } catch (const Error& e) {
    if (!h.units.empty() && !wanted) in.FailAt(h.units_line, e.what());
    throw;
  }
}

LammpsFrame ReadFrame(const std::string& path, const LammpsFrameOptions& options, bool single_frame) {
  const std::string text = io_detail::ReadWholeFile(path);
  LineReader scan(path, text);
  const std::vector<FrameHead> frames =
      ScanFrames(scan, kAtoms, [](const LineReader& in, const std::vector<std::string>& cols) { MapAtomColumns(in, cols); },
                 single_frame ? 2 : 0);
  if (frames.empty()) throw Error(path + ": empty file, expected 'ITEM: TIMESTEP'");
  if (single_frame && frames.size() > 1)
    scan.FailAt(frames[1].first_line, "unexpected content after the " + std::to_string(frames[0].n) +
                                          " atoms (multi-frame dumps are not supported here: use jampack import-lammps --frame)");
  const std::size_t k = options.frame ? *options.frame : frames.size() - 1;
  LammpsFrame out;
  if (k >= frames.size())
    throw Error(path + ": frame " + std::to_string(k) + " asked for, the file has " + std::to_string(frames.size()) +
                " frame(s) (0 to " + std::to_string(frames.size() - 1) + ")");
  const FrameHead& h = frames[k];
  if (!h.Complete()) {
    std::string hint;
    if (k > 0 && frames[k - 1].Complete())
      hint = "; --frame " + std::to_string(k - 1) + " reads the frame before it";
    scan.FailAt(h.header_cut ? h.first_line : h.columns_line + int(h.found) + 1,
                TruncationText(h, k, kAtoms) + hint);
  }
  for (std::size_t f = 0; f < frames.size(); ++f)
    if (f != k && !frames[f].Complete()) out.notes.push_back(path + ": " + TruncationText(frames[f], f, kAtoms));

  LineReader in = ReaderAt(path, text, h.columns_line);
  const AtomColumns c = MapAtomColumns(in, h.columns);
  out.units = UnitsFor(in, h, options.units);
  const LammpsUnits& u = out.units;
  out.timestep = h.timestep;
  out.frame = k;
  out.frames = frames.size();

  struct Row {
    std::int64_t id;
    int type;
    double radius;
    Vec3 x, v, w, f;
  };
  std::vector<Row> rows;
  rows.reserve(h.n);
  io_detail::PlausibilityCheck plausible;
  std::unordered_map<std::int64_t, int> id_line;
  std::string_view line;
  auto triple = [&](const std::vector<std::string_view>& t, const int col[3], const std::string& what) {
    Vec3 v;
    for (int a = 0; a < 3; ++a) v[a] = ParseFinite(in, t[col[a]], what);
    return v;
  };
  for (std::size_t r = 0; r < h.n; ++r) {
    in.Next(&line);  // present: pass 1 counted the rows
    const auto t = Tokens(line);
    if (t.size() != h.columns.size())
      in.Fail("expected " + std::to_string(h.columns.size()) + " columns, found " + std::to_string(t.size()));
    Row row{};
    row.id = ParseInt(in, t[c.id], "atom id");
    if (!id_line.emplace(row.id, in.line_number()).second)
      in.Fail("duplicate atom id " + std::to_string(row.id) + " (first on line " + std::to_string(id_line[row.id]) + ")");
    const std::string who = " of atom " + std::to_string(row.id);
    row.type = c.type >= 0 ? int(ParseInt(in, t[c.type], "type" + who)) : 1;
    row.radius = c.radius_factor * ParseFinite(in, t[c.radius], "radius" + who) * u.length;
    if (!(row.radius > 0.0)) in.Fail("atom " + std::to_string(row.id) + ": radius must be > 0");
    plausible.Radius(in, row.radius, "atom " + std::to_string(row.id));
    const Vec3 x = triple(t, c.pos, "position" + who);
    if (c.scaled) {  // fractional: x = h s (h upper triangular, the tilts in h's first rows)
      row.x = Vec3(x[0] * h.len[0] + x[1] * h.tilt[0] + x[2] * h.tilt[1], x[1] * h.len[1] + x[2] * h.tilt[2],
                   x[2] * h.len[2]) * u.length;
    } else {
      for (int a = 0; a < 3; ++a) row.x[a] = (x[a] - h.lo[a]) * u.length;
    }
    if (c.v[0] >= 0) row.v = triple(t, c.v, "velocity" + who) * u.Velocity();
    if (c.w[0] >= 0) row.w = triple(t, c.w, "angular velocity" + who) * u.AngularVelocity();
    if (c.f[0] >= 0) row.f = triple(t, c.f, "force" + who) * u.Force();
    rows.push_back(row);
  }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.id < b.id; });

  State& s = out.state;
  if (h.tilt[0] == 0.0 && h.tilt[1] == 0.0 && h.tilt[2] == 0.0)
    s.packing.box = Box::Orthorhombic(h.len[0] * u.length, h.len[1] * u.length, h.len[2] * u.length);
  else
    s.packing.box = Box::Triclinic(h.len[0] * u.length, h.len[1] * u.length, h.len[2] * u.length,
                                   h.tilt[0] * u.length, h.tilt[1] * u.length, h.tilt[2] * u.length);
  nlohmann::json types = nlohmann::json::array(), ids = nlohmann::json::array();
  for (const Row& row : rows) {
    s.packing.radius.push_back(row.radius);
    s.packing.position.push_back(row.x);
    if (c.v[0] >= 0) s.velocity.push_back(row.v);
    if (c.w[0] >= 0) s.angular_velocity.push_back(row.w);
    if (c.f[0] >= 0) out.force.push_back(row.f);
    out.ids.push_back(row.id);
    ids.push_back(row.id);
    types.push_back(row.type);
  }
  s.meta["source"] = {{"file", path}, {"format", FormatName(FileFormat::kLammpsDump)}, {"frame", k},
                      {"frames", frames.size()}, {"timestep", h.timestep}};
  s.meta["timestep"] = h.timestep;
  nlohmann::json lmp = {{"units", u.style},
                        {"to_si",
                         {{"length_m", u.length}, {"mass_kg", u.mass}, {"time_s", u.time},
                          {"velocity_m_s", u.Velocity()}, {"force_n", u.Force()}}},
                        {"columns", h.columns},
                        {"ignored_columns", c.ignored},
                        {"ids", ids}};
  if (c.type >= 0) lmp["types"] = types;
  s.meta["lammps"] = lmp;
  std::string why;
  if (!s.IsValid(&why)) throw Error(path + ": " + why);
  plausible.Finish(path, s.packing, h.first_line);  // the BOX BOUNDS of this frame's header
  return out;
}

// ------------------------------------------------------------------ pair/local

// Tangential remainders below this fraction of the pair force are round-off (set to zero).
constexpr double kRoundOffTangential = 1e-12;

// An integer id, also when written as a float ("3" or "3.0", as dump local may print it).
std::int64_t ParseId(const LineReader& in, std::string_view token, const std::string& what) {
  const double v = ParseFinite(in, token, what);
  if (v != std::floor(v) || std::fabs(v) > 9.0e15) in.Fail(what + " must be an integer, found " + Quote(token));
  return static_cast<std::int64_t>(v);
}

}  // namespace

LammpsUnits LammpsUnitStyle(const std::string& style) {
  LammpsUnits u;
  u.style = style;
  if (style == "si") return u;
  if (style == "cgs") {
    u.length = 1e-2, u.mass = 1e-3, u.time = 1.0;
    return u;
  }
  if (style == "micro") {
    u.length = 1e-6, u.mass = 1e-15, u.time = 1e-6;
    return u;
  }
  throw Error("LAMMPS unit style '" + style + "' is not supported (si, cgs or micro)");
}

LammpsFrame ReadLammpsDumpFrame(const std::string& path, const LammpsFrameOptions& options) {
  return ReadFrame(path, options, false);
}

State ReadLammpsDump(const std::string& path) { return ReadFrame(path, {}, true).state; }

PairLocalSummary ReadLammpsPairLocal(const std::string& path, LammpsFrame& frame,
                                     const std::vector<std::string>& columns) {
  const std::string text = io_detail::ReadWholeFile(path);
  LineReader scan(path, text);
  const std::vector<FrameHead> frames =
      ScanFrames(scan, kEntries, [](const LineReader&, const std::vector<std::string>&) {});
  if (frames.empty()) throw Error(path + ": empty file, expected 'ITEM: TIMESTEP'");
  std::size_t k = frames.size();
  for (std::size_t f = 0; f < frames.size() && k == frames.size(); ++f)
    if (!frames[f].header_cut && frames[f].timestep == frame.timestep) k = f;
  if (k == frames.size())
    throw Error(path + ": no frame at timestep " + std::to_string(frame.timestep) + " (the dump's frame)");
  const FrameHead& h = frames[k];
  if (!h.Complete()) scan.FailAt(h.columns_line + int(h.found) + 1, TruncationText(h, k, kEntries));

  LineReader in = ReaderAt(path, text, h.columns_line);
  const std::vector<std::string> names = columns.empty() ? h.columns : columns;
  if (names.size() != h.columns.size())
    in.Fail(std::to_string(names.size()) + " column meanings given for " + std::to_string(h.columns.size()) +
            " ENTRIES columns");
  std::map<std::string, int> col;
  static const std::vector<std::string> known = {"patom1", "patom2", "dist", "eng", "force", "fx", "fy", "fz",
                                                 "p1", "p2", "p3", "p4", "p5", "p6", "p7", "p8", "p9", "p10",
                                                 "p11", "p12"};
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (names[c] == "-") continue;
    if (std::find(known.begin(), known.end(), names[c]) == known.end())
      in.Fail("unknown pair/local column '" + names[c] + "' (expected patom1 patom2 dist eng force fx fy fz p1..p12 or -)" +
              (columns.empty() ? ": name the columns with --pair-local-columns" : ""));
    if (!col.emplace(names[c], int(c)).second) in.Fail("pair/local column '" + names[c] + "' given twice");
  }
  for (const char* need : {"patom1", "patom2", "fx", "fy", "fz"})
    if (!col.count(need))
      in.Fail(std::string("the pair/local columns have no '") + need + "' (needed: patom1 patom2 fx fy fz)");
  PairLocalSummary sum;
  sum.tangential = col.count("p1") && col.count("p2") && col.count("p3");

  const LammpsUnits& u = frame.units;
  const Packing& p = frame.state.packing;
  std::unordered_map<std::int64_t, std::size_t> rank;
  for (std::size_t i = 0; i < frame.ids.size(); ++i) rank[frame.ids[i]] = i;
  std::map<std::pair<std::size_t, std::size_t>, int> seen;
  std::vector<Contact> contacts;
  std::string_view line;
  for (std::size_t r = 0; r < h.n; ++r) {
    in.Next(&line);
    const auto t = Tokens(line);
    if (t.size() != h.columns.size())
      in.Fail("expected " + std::to_string(h.columns.size()) + " columns, found " + std::to_string(t.size()));
    ++sum.rows;
    std::size_t a[2];
    for (int e = 0; e < 2; ++e) {
      const std::string which = e == 0 ? "patom1" : "patom2";
      const std::int64_t id = ParseId(in, t[col[which]], which);
      const auto it = rank.find(id);
      if (it == rank.end())
        in.Fail(which + " = " + std::to_string(id) + ": no atom with this id in the dump's frame");
      a[e] = it->second;
    }
    if (a[0] == a[1]) in.Fail("a pair of atom " + std::to_string(frame.ids[a[0]]) + " with itself");
    Vec3 f1(ParseFinite(in, t[col["fx"]], "fx"), ParseFinite(in, t[col["fy"]], "fy"), ParseFinite(in, t[col["fz"]], "fz"));
    if (sum.tangential)
      f1 += Vec3(ParseFinite(in, t[col["p1"]], "p1"), ParseFinite(in, t[col["p2"]], "p2"), ParseFinite(in, t[col["p3"]], "p3"));
    f1 *= u.Force();  // force on patom1
    if (f1 == Vec3::Zero()) {
      ++sum.skipped;
      continue;
    }
    Contact c;
    c.i = Index(std::min(a[0], a[1]));
    c.j = Index(std::max(a[0], a[1]));
    const auto [it, fresh] = seen.emplace(std::make_pair(std::size_t(c.i), std::size_t(c.j)), in.line_number());
    if (!fresh)
      in.Fail("pair " + std::to_string(frame.ids[c.i]) + " " + std::to_string(frame.ids[c.j]) +
              " given twice (first on line " + std::to_string(it->second) + ")");
    const Vec3 raw = p.position[c.j] - p.position[c.i];
    const Vec3 branch = p.box.MinimumImage(raw);
    const Mat3& hm = p.box.h();
    for (int q = 0; q < 3; ++q) c.shift[q] = std::round((branch[q] - raw[q]) / hm(q, q));
    const double r_ij = branch.norm();
    if (col.count("dist")) {
      const double dist = ParseFinite(in, t[col["dist"]], "dist") * u.length;
      if (!(std::fabs(dist - r_ij) <= 1e-6 * r_ij))
        in.Fail("dist " + io_detail::Dec17(dist) + " m but the dump's positions are " + io_detail::Dec17(r_ij) +
                " m apart (files of different timesteps, or positions written with too few digits?)");
    }
    const Vec3 n = branch / r_ij;
    const Vec3 fj = std::size_t(c.i) == a[0] ? Vec3(-f1) : f1;  // the force on j
    c.normal_force = fj.dot(n);
    c.tangential = c.normal_force * n - fj;  // the tangential force on i (State's convention)
    // A purely normal pair force (frictionless LAMMPS run) leaves a remainder of round-off, from
    // the branch vector recomputed here: it is no tangential force.
    if (c.tangential.norm() <= kRoundOffTangential * fj.norm()) c.tangential = Vec3::Zero();
    contacts.push_back(c);
  }
  std::sort(contacts.begin(), contacts.end(),
            [](const Contact& x, const Contact& y) { return std::tie(x.i, x.j) < std::tie(y.i, y.j); });
  sum.contacts = contacts.size();
  if (frame.force.empty()) {
    sum.force_mismatch = std::nan("");
  } else {
    std::vector<Vec3> total(p.size(), Vec3::Zero());
    for (const Contact& c : contacts) {
      const Vec3 n = p.box.MinimumImage(p.position[c.j] - p.position[c.i]).normalized();
      const Vec3 fj = c.normal_force * n - c.tangential;
      total[c.j] += fj;
      total[c.i] -= fj;
    }
    double worst = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) worst = std::max(worst, (frame.force[i] - total[i]).norm());
    for (const Contact& c : contacts) scale = std::max(scale, std::hypot(c.normal_force, c.tangential.norm()));
    sum.force_mismatch = scale > 0.0 ? worst / scale : worst;
  }
  frame.state.contacts = std::move(contacts);
  frame.state.meta["lammps"]["pair_local"] = {{"file", path},       {"frame", k},
                                              {"rows", sum.rows},   {"contacts", sum.contacts},
                                              {"skipped_zero_force", sum.skipped},
                                              {"tangential", sum.tangential}, {"columns", names}};
  return sum;
}

}  // namespace jampack
