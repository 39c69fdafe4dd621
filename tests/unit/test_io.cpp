// I/O oracles: bit-exact native round trip, exchange-format round trips, every bad-input case of
// the readers (message names path and line), truncation detection and atomic writes.
#include "jampack/core/error.h"
#include "jampack/core/limits.h"
#include "jampack/core/rng.h"
#include "jampack/io/atomic_file.h"
#include "jampack/io/formats.h"
#include "jampack/io/lammps_import.h"
#include "jampack/io/state_file.h"
#include "jampack/io/vtk.h"
#include "support/expect_error.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

namespace jampack {
namespace {

namespace fs = std::filesystem;
using testing_support::ExpectThrowWith;

// Each test gets its own scratch directory (ctest runs tests in parallel processes). The suite is
// called "io" (lower case) so that `ctest -R io` selects all of these tests.
class io : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           (std::string("jampack_test_io_") + info->name() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void WriteText(const std::string& path, const std::string& text) const {
    std::ofstream(path, std::ios::binary) << text;
  }
  std::string ReadText(const std::string& path) const {
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
  }
  // Names of every file in the scratch directory.
  std::vector<std::string> Files() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(dir_)) out.push_back(e.path().filename().string());
    return out;
  }
  fs::path dir_;
};

// A finite double from random bits: covers subnormals, negative zero, huge and tiny exponents.
double RandomBitsDouble(Rng& rng) {
  for (;;) {
    const std::uint64_t bits = rng.NextU64();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (std::isfinite(v)) return v;
  }
}
Vec3 RandomBitsVec(Rng& rng) { return Vec3(RandomBitsDouble(rng), RandomBitsDouble(rng), RandomBitsDouble(rng)); }

// A state exercising every field with awkward values.
State AwkwardState(std::size_t n, std::uint64_t seed) {
  Rng rng(seed);
  State s;
  Mat3 h;
  h << 1.5e-3, 2e-4, -3e-5, 0.0, 1.2e-3, 1e-4, 0.0, 0.0, 9e-4;
  h(0, 1) = rng.Uniform(-1e-4, 1e-4);  // random tilt, still positive volume
  s.packing.box = Box::FromMatrix(h);
  for (std::size_t i = 0; i < n; ++i) {
    // Radii: random mantissa bits within the readers' plausible range (core/limits.h: a state
    // with denormal or 1e300 radii is refused as physically impossible); positions, velocities
    // and contacts keep arbitrary bit patterns.
    const double r = std::ldexp(1.0 + rng.Uniform(), -18 - static_cast<int>(rng.Below(4)));  // 0.5 .. 7.6 um
    s.packing.radius.push_back(r);
    s.packing.position.push_back(RandomBitsVec(rng));
    s.velocity.push_back(RandomBitsVec(rng));
    s.angular_velocity.push_back(RandomBitsVec(rng));
    s.rotation.push_back(RandomBitsVec(rng));
  }
  // A few hand-picked values in every array.
  s.packing.radius[0] = limits::kMinRadius;  // the smallest radius a reader accepts
  s.packing.radius[1] = 1e-4;
  s.packing.position[0] = Vec3(-0.0, -1e-310, std::numeric_limits<double>::max());
  s.velocity[0] = Vec3(-std::numeric_limits<double>::min(), 0.1, -1.0 / 3.0);
  for (std::size_t c = 0; c < 2 * n; ++c) {
    Contact k;
    k.i = static_cast<Index>(rng.Below(n));
    k.j = static_cast<Index>((k.i + 1 + rng.Below(n - 1)) % n);
    k.shift = Vec3(-1.0, 0.0, 1.0);
    k.normal_force = RandomBitsDouble(rng);
    k.tangential = RandomBitsVec(rng);
    s.contacts.push_back(k);
  }
  s.meta = {{"program", "jampack"},
            {"version", "0.1.0"},
            {"seed", std::numeric_limits<std::uint64_t>::max()},
            {"text", "line\nbreak \"quoted\" \u00fcnicode \t tab"},
            {"nested", {{"a", {1, 2.5e-300, -0.0, 0.1}}, {"b", nullptr}, {"c", true}}}};
  return s;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
void ExpectSameBits(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(SameBits(a[i][k], b[i][k])) << what << " " << i << "," << k;
}
void ExpectBitIdentical(const State& a, const State& b) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(SameBits(a.packing.box.h()(r, c), b.packing.box.h()(r, c)));
  ASSERT_EQ(a.packing.radius.size(), b.packing.radius.size());
  for (std::size_t i = 0; i < a.packing.radius.size(); ++i)
    ASSERT_TRUE(SameBits(a.packing.radius[i], b.packing.radius[i])) << "radius " << i;
  ExpectSameBits(a.packing.position, b.packing.position, "position");
  ExpectSameBits(a.velocity, b.velocity, "velocity");
  ExpectSameBits(a.angular_velocity, b.angular_velocity, "angular_velocity");
  ExpectSameBits(a.rotation, b.rotation, "rotation");
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t c = 0; c < a.contacts.size(); ++c) {
    const Contact &x = a.contacts[c], &y = b.contacts[c];
    EXPECT_EQ(x.i, y.i);
    EXPECT_EQ(x.j, y.j);
    EXPECT_TRUE(SameBits(x.normal_force, y.normal_force));
    ExpectSameBits({x.shift, x.tangential}, {y.shift, y.tangential}, "contact");
  }
  EXPECT_EQ(a.meta, b.meta);
  EXPECT_EQ(a.meta.dump(), b.meta.dump());
}

// Expects fn() to throw Error whose message starts with "path:line:" and contains `what`.
void ExpectErrorAt(const std::function<void()>& fn, const std::string& path, int line, const std::string& what) {
  try {
    fn();
    ADD_FAILURE() << "no error for " << path << " (expected line " << line << ": " << what << ")";
  } catch (const Error& e) {
    const std::string msg = e.what();
    const std::string where = path + ":" + std::to_string(line) + ":";
    EXPECT_EQ(msg.rfind(where, 0), 0u) << "message '" << msg << "' does not start with '" << where << "'";
    EXPECT_NE(msg.find(what), std::string::npos) << "message '" << msg << "' lacks '" << what << "'";
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  }
}

// ------------------------------------------------------------------ native format

TEST_F(io, NativeRoundTripIsBitExact) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const State s = AwkwardState(40, seed);
    const std::string p = Path("s.jpk");
    WriteStateFile(s, p);
    const State back = ReadStateFile(p);
    ExpectBitIdentical(s, back);
    // Writing what was read gives the same bytes.
    const std::string p2 = Path("s2.jpk");
    WriteStateFile(back, p2);
    EXPECT_EQ(ReadText(p), ReadText(p2));
    // ReadAnyState finds the native format by its magic line, whatever the extension.
    fs::copy_file(p, Path("s.bin"), fs::copy_options::overwrite_existing);
    ExpectBitIdentical(s, ReadAnyState(Path("s.bin")));
  }
}

TEST_F(io, NativeOptionalColumnsStayAbsent) {
  State s = AwkwardState(5, 9);
  s.velocity.clear();
  s.rotation.clear();
  s.contacts.clear();
  const std::string p = Path("partial.jpk");
  WriteStateFile(s, p);
  EXPECT_NE(ReadText(p).find("particles 5 radius x y z wx wy wz\n"), std::string::npos);
  const State back = ReadStateFile(p);
  EXPECT_TRUE(back.velocity.empty());
  EXPECT_TRUE(back.rotation.empty());
  EXPECT_EQ(back.angular_velocity.size(), 5u);
  ExpectBitIdentical(s, back);
}

TEST_F(io, NativeWriterRefusesInvalidState) {
  State s = AwkwardState(5, 4);
  s.packing.radius[2] = std::nan("");
  const std::string p = Path("bad.jpk");
  EXPECT_THROW(WriteStateFile(s, p), Error);
  EXPECT_TRUE(Files().empty());
}

// A small valid file; the bad-input cases below each change one thing.
const char* const kValid =
    "jampack-state 1\n"                                        // 1
    "meta {\"seed\":7}\n"                                      // 2
    "box 0x1p+0 0 0 0 0x1p+0 0 0 0 0x1p+0\n"                   // 3
    "particles 2 radius x y z vx vy vz\n"                      // 4
    "0x1p-3 0.1 0.2 0.3 0 0 0\n"                               // 5
    "0x1p-3 0.6 0.2 0.3 1 -2 3e-3\n"                           // 6
    "contacts 1 i j sx sy sz fn tx ty tz\n"                    // 7
    "0 1 0 0 -1 0x1.8p+1 0 0 0\n"                              // 8
    "end\n";                                                   // 9

std::string ReplaceLine(const std::string& text, int line, const std::string& with) {
  std::istringstream in(text);
  std::string out, l;
  for (int i = 1; std::getline(in, l); ++i) out += (i == line ? with : l) + "\n";
  return out;
}

TEST_F(io, NativeValidSampleReads) {
  const std::string p = Path("ok.jpk");
  WriteText(p, kValid);
  const State s = ReadStateFile(p);
  ASSERT_EQ(s.packing.size(), 2u);
  EXPECT_EQ(s.packing.radius[0], 0.125);
  EXPECT_EQ(s.velocity[1], Vec3(1, -2, 3e-3));
  ASSERT_EQ(s.contacts.size(), 1u);
  EXPECT_EQ(s.contacts[0].normal_force, 3.0);
  EXPECT_EQ(s.contacts[0].shift, Vec3(0, 0, -1));
  EXPECT_EQ(s.meta["seed"], 7);
}

// Format version 2 adds the law line (State::law): every field of the law round-trips bit for
// bit, "law none" stays empty, a version-1 file (kValid) reads with no law, and a bad law line
// names its line.
TEST_F(io, NativeLawLineRoundTripsBitExact) {
  State s = ReadStateFile([&] {
    const std::string p = Path("v1.jpk");
    WriteText(p, kValid);
    return p;
  }());
  EXPECT_FALSE(s.law.has_value());  // version 1: no law line
  const std::string p = Path("law.jpk");
  WriteStateFile(s, p);
  {
    std::ifstream in(p);
    std::string l1, l2, l3;
    std::getline(in, l1), std::getline(in, l2), std::getline(in, l3);
    EXPECT_EQ(l1, "jampack-state 2");
    EXPECT_EQ(l3, "law none");
  }
  EXPECT_FALSE(ReadStateFile(p).law.has_value());
  for (const ContactLaw::Kind kind : {ContactLaw::kHertz, ContactLaw::kHarmonic}) {
    ContactLaw law;
    law.kind = kind;
    law.material.shear_modulus = 29e9 / 3.0;  // not representable in decimal: a hexfloat test
    law.material.poisson = 0.1 + 0.2;
    law.material.density = 2500.0 * (1.0 + 1e-15);
    law.material.friction = 1.0 / 3.0;
    law.epsilon = 1e-9 / 7.0;
    law.alpha = 2.5;
    s.law = law;
    WriteStateFile(s, p);
    const State back = ReadStateFile(p);
    ASSERT_TRUE(back.law.has_value());
    EXPECT_TRUE(*back.law == law);
    EXPECT_EQ(back.law->material.shear_modulus, law.material.shear_modulus);
    EXPECT_EQ(back.law->alpha, 2.5);
    // The JSON form reads back to the same law, bit for bit.
    EXPECT_TRUE(ContactLawFromJson(nlohmann::json::parse(ToJson(law).dump())) == law);
  }
  const std::string v2 = ReplaceLine(ReplaceLine(kValid, 1, "jampack-state 2"), 2, "meta {}\nlaw none");
  const std::string bad = Path("badlaw.jpk");
  struct Case {
    std::string with, what;
  };
  for (const Case& c : std::vector<Case>{
           {"law hertz 1 2", "'law' needs 'none' or a kind"},
           {"law coulomb 1 0.2 2500 0 1 2", "unknown law 'coulomb'"},
           {"law hertz -1 0.2 2500 0 1 2", "shear modulus must be finite and > 0"},
           {"law hertz 1e9 0.2 2500 -0.5 1 2", "friction coefficient must be finite and >= 0"},
           {"law harmonic 1e9 0.2 2500 0 1 0.5", "exponent alpha must be finite and > 1"},
           {"law hertz 1e9 0.2 2500 nan 1 2", "non-finite value 'nan' for law friction"},
           {"box 0x1p+0 0 0 0 0x1p+0 0 0 0 0x1p+0", "expected the 'law' line"},
       }) {
    SCOPED_TRACE(c.with);
    WriteText(bad, ReplaceLine(v2, 3, c.with));
    ExpectErrorAt([&] { ReadStateFile(bad); }, bad, 3, c.what);
  }
  EXPECT_THROW(ContactLawFromJson(nlohmann::json{{"kind", "hertz"}}), Error);
}

TEST_F(io, NativeBadInputsNamePathAndLine) {
  struct Case {
    int line;              // line to replace (0: use `text` as the whole file)
    std::string with;      // replacement line
    int error_line;        // expected line in the message
    std::string what;      // expected part of the message
  };
  const std::vector<Case> cases = {
      {1, "jampack-stat 1", 1, "not a jampack state file"},
      {1, "xyz", 1, "not a jampack state file"},
      {1, "jampack-state 3", 1, "unsupported state file version 3"},
      {1, "jampack-state one", 1, "malformed integer"},
      {2, "meta {\"seed\":", 2, "malformed meta JSON"},
      {2, "meta [1,2]", 2, "meta must be a JSON object"},
      {2, "mets {}", 2, "expected the 'meta' line"},
      {3, "box 1 0 0 0 1 0 0 0", 3, "9 numbers"},
      {3, "box 1 0 0 0 -1 0 0 0 1", 3, "box volume must be positive"},
      {3, "box 1 0 0 0 1 0 0 0 nan", 3, "non-finite"},
      {5, "0x1p-3 0.1 0.2x 0.3 0 0 0", 5, "malformed number '0.2x'"},
      {5, "0x1p-3 0.1 0.2 0.3 0 0", 5, "expected 7 values, found 6"},
      {5, "0x1p-3 0.1 0.2 0.3 0 0 0 0", 5, "expected 7 values, found 8"},
      {5, "nan 0.1 0.2 0.3 0 0 0", 5, "non-finite value 'nan' for radius of particle 0"},
      {6, "0x1p-3 inf 0.2 0.3 0 0 0", 6, "non-finite value 'inf'"},
      {6, "0x1p-3 0.1 0.2 0.3 -infinity 0 0", 6, "non-finite"},
      {6, "0x1p-3 0.1 0.2 0.3 1e999 0 0", 6, "non-finite"},
      {5, "0 0.1 0.2 0.3 0 0 0", 5, "radius must be > 0"},
      {6, "-0x1p-3 0.1 0.2 0.3 0 0 0", 6, "radius must be > 0"},
      {4, "particles 3 radius x y z vx vy vz", 7, "found 2 particle lines, but the header says 3"},
      {4, "particles 1 radius x y z vx vy vz", 6, "more particle lines"},
      {4, "particles -1 radius x y z vx vy vz", 4, "must not be negative"},
      {4, "particles 2 radius x y z vx vy", 4, "must be followed by"},
      {4, "particles 2 radius x y z qx qy qz", 4, "unknown particle column"},
      {7, "contacts 2 i j sx sy sz fn tx ty tz", 9, "found 1 contact lines, but the header says 2"},
      {7, "contacts 0 i j sx sy sz fn tx ty tz", 8, "more contact lines"},
      {7, "contacts 1 i j", 7, "contact columns"},
      {8, "0 2 0 0 -1 0x1.8p+1 0 0 0", 8, "joins invalid particles"},
      {8, "1 1 0 0 -1 0x1.8p+1 0 0 0", 8, "joins invalid particles"},
      {8, "0 1.5 0 0 -1 0x1.8p+1 0 0 0", 8, "malformed integer"},
      {9, "ends", 9, "expected 'end'"},
  };
  const std::string p = Path("bad.jpk");
  for (const Case& c : cases) {
    SCOPED_TRACE("line " + std::to_string(c.line) + " -> '" + c.with + "'");
    WriteText(p, ReplaceLine(kValid, c.line, c.with));
    ExpectErrorAt([&] { ReadStateFile(p); }, p, c.error_line, c.what);
    ExpectErrorAt([&] { ReadAnyState(p); }, p, c.error_line, c.what);
  }
  // Missing "end" line, trailing garbage, unterminated "end", empty file.
  const std::string valid = kValid;
  WriteText(p, valid.substr(0, valid.size() - 4));
  ExpectErrorAt([&] { ReadStateFile(p); }, p, 9, "expected 'end'");
  WriteText(p, valid + "garbage\n");
  ExpectErrorAt([&] { ReadStateFile(p); }, p, 10, "trailing garbage");
  WriteText(p, valid + "\n");
  ExpectErrorAt([&] { ReadStateFile(p); }, p, 10, "trailing garbage");
  WriteText(p, valid.substr(0, valid.size() - 1));
  ExpectErrorAt([&] { ReadStateFile(p); }, p, 9, "not newline-terminated");
  WriteText(p, "");
  ExpectErrorAt([&] { ReadStateFile(p); }, p, 1, "unexpected end of file");
}

TEST_F(io, MissingFileNamesPath) {
  const std::string p = Path("does-not-exist.jpk");
  for (auto fn : std::vector<std::function<void()>>{[&] { ReadStateFile(p); }, [&] { ReadAnyState(p); },
                                                    [&] { ReadExtendedXyz(p); }, [&] { ReadLammpsData(p); },
                                                    [&] { ReadXyzrTable(p, Vec3(1, 1, 1)); }}) {
    try {
      fn();
      ADD_FAILURE() << "no error for a missing file";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).rfind(p + ": cannot open", 0), 0u) << e.what();
    }
  }
}

TEST_F(io, TruncatedNativeFileAlwaysThrows) {
  State s = AwkwardState(4, 5);
  s.contacts.resize(3);
  const std::string full_path = Path("full.jpk");
  WriteStateFile(s, full_path);
  const std::string full = ReadText(full_path);
  ASSERT_GT(full.size(), 200u);
  const std::string p = Path("cut.jpk");
  // Every proper prefix, from the empty file to the one missing only the final newline.
  for (std::size_t cut = 0; cut < full.size(); ++cut) {
    WriteText(p, full.substr(0, cut));
    try {
      ReadStateFile(p);
      ADD_FAILURE() << "truncation at byte " << cut << " of " << full.size() << " not detected";
    } catch (const Error& e) {
      ASSERT_EQ(std::string(e.what()).rfind(p + ":", 0), 0u) << e.what();
    }
  }
}

// ------------------------------------------------------------------ exchange formats

// A plausible packing: positions inside a triclinic or orthorhombic box, velocities optional.
State PlainState(std::size_t n, bool triclinic, bool with_velocity, std::uint64_t seed) {
  Rng rng(seed);
  State s;
  Mat3 h = Mat3::Zero();
  h(0, 0) = 1.1e-3;
  h(1, 1) = 0.9e-3;
  h(2, 2) = 1.3e-3;
  if (triclinic) {
    h(0, 1) = 1.7e-4;
    h(0, 2) = -2.1e-4;
    h(1, 2) = 0.3e-4;
  }
  s.packing.box = Box::FromMatrix(h);
  for (std::size_t i = 0; i < n; ++i) {
    s.packing.radius.push_back(rng.Uniform(0.5e-4, 1.5e-4));
    s.packing.position.push_back(h * Vec3(rng.Uniform(), rng.Uniform(), rng.Uniform()));
    if (with_velocity) {
      s.velocity.push_back(Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 1e-3);
      s.angular_velocity.push_back(Vec3(rng.Normal(), rng.Normal(), rng.Normal()) * 10.0);
    }
  }
  s.meta = {{"version", "0.1.0"}, {"seed", 12345}};
  return s;
}

void ExpectClose(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-15 * std::max(std::abs(a), std::abs(b))) << what << ": " << a << " vs " << b;
}
void ExpectGeometryClose(const State& a, const State& b, bool velocities) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) ExpectClose(a.packing.box.h()(r, c), b.packing.box.h()(r, c), "box");
  ASSERT_EQ(a.packing.size(), b.packing.size());
  for (std::size_t i = 0; i < a.packing.size(); ++i) {
    ExpectClose(a.packing.radius[i], b.packing.radius[i], "radius");
    for (int k = 0; k < 3; ++k) ExpectClose(a.packing.position[i][k], b.packing.position[i][k], "position");
    if (velocities)
      for (int k = 0; k < 3; ++k) {
        ExpectClose(a.velocity[i][k], b.velocity[i][k], "velocity");
        ExpectClose(a.angular_velocity[i][k], b.angular_velocity[i][k], "angular velocity");
      }
  }
}

TEST_F(io, ExtendedXyzRoundTrip) {
  for (bool triclinic : {false, true}) {
    const State s = PlainState(30, triclinic, false, 21);
    const std::string p = Path("s.xyz");
    WriteExtendedXyz(s, p);
    const std::string text = ReadText(p);
    EXPECT_EQ(text.rfind("30\nLattice=\"", 0), 0u);
    EXPECT_NE(text.find("Properties=species:S:1:pos:R:3:radius:R:1 pbc=\"T T T\""), std::string::npos);
    EXPECT_NE(text.find("jampack=\"version=0.1.0 seed=12345\""), std::string::npos);
    const State back = ReadExtendedXyz(p);
    ExpectGeometryClose(s, back, false);
    EXPECT_EQ(back.meta["seed"], 12345);
    EXPECT_EQ(back.meta["version"], "0.1.0");
    ExpectGeometryClose(s, ReadAnyState(p), false);
  }
}

TEST_F(io, ExtendedXyzForeignColumnsAndErrors) {
  const std::string p = Path("a.xyz");
  // Another program's file: extra columns, different order, lower-case keys.
  WriteText(p,
            "2\n"
            "lattice=\"2 0 0 0 2 0 0 0 2\" properties=id:I:1:radius:R:1:species:S:1:pos:R:3 Time=0.0\n"
            "1 0.25 Si 0.5 0.5 0.5\n"
            "2 0.3 Si 1.5 1.5 1.5\n");
  const State s = ReadExtendedXyz(p);
  ASSERT_EQ(s.packing.size(), 2u);
  EXPECT_EQ(s.packing.radius[1], 0.3);
  EXPECT_EQ(s.packing.position[1], Vec3(1.5, 1.5, 1.5));
  EXPECT_EQ(s.packing.box.h()(2, 2), 2.0);

  const std::string head = "2\nLattice=\"2 0 0 0 2 0 0 0 2\" Properties=species:S:1:pos:R:3:radius:R:1\n";
  const std::string a1 = "S 0.5 0.5 0.5 0.25\n";
  WriteText(p, "2\nProperties=species:S:1:pos:R:3:radius:R:1\n" + a1 + a1);
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 2, "Lattice");
  WriteText(p, head + a1 + "S 1 1 1 nan\n");
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 4, "non-finite");
  WriteText(p, head + a1 + "S 1 1 1 -0.2\n");
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 4, "radius must be > 0");
  WriteText(p, head + a1);
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 4, "unexpected end of file");
  WriteText(p, head + a1 + "S 1 1 1\n");
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 4, "expected 5 columns");
  WriteText(p, head + a1 + a1 + "S 1 1 1 1\n");
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 5, "multi-frame");
  WriteText(p, "two\n");
  ExpectErrorAt([&] { ReadExtendedXyz(p); }, p, 1, "malformed integer");
}

TEST_F(io, LammpsDataRoundTrip) {
  for (bool triclinic : {false, true}) {
    const State s = PlainState(25, triclinic, true, 22);
    const std::string p = Path("s.data");
    WriteLammpsData(s, p, 1234.5);
    const std::string text = ReadText(p);
    EXPECT_NE(text.find("\n25 atoms\n1 atom types\n"), std::string::npos);
    EXPECT_NE(text.find("\nAtoms # sphere\n"), std::string::npos);
    EXPECT_NE(text.find("\nVelocities\n"), std::string::npos);
    EXPECT_EQ(text.find("xy xz yz") != std::string::npos, triclinic);
    // Diameter and density columns.
    std::istringstream atoms(text.substr(text.find("Atoms # sphere\n\n") + 16));
    double id, type, d, rho;
    atoms >> id >> type >> d >> rho;
    EXPECT_EQ(id, 1);
    EXPECT_EQ(d, 2 * s.packing.radius[0]);
    EXPECT_EQ(rho, 1234.5);
    const State back = ReadLammpsData(p);
    ExpectGeometryClose(s, back, true);
    ExpectGeometryClose(s, ReadAnyState(p), true);
  }
  // Without velocities there is no Velocities section and none is read back.
  const State s = PlainState(5, false, false, 23);
  WriteLammpsData(s, Path("nv.lmp"));
  EXPECT_EQ(ReadText(Path("nv.lmp")).find("Velocities"), std::string::npos);
  EXPECT_TRUE(ReadAnyState(Path("nv.lmp")).velocity.empty());
}

TEST_F(io, LammpsDataFromOtherWriters) {
  // Comments, blank lines, extra header keywords, a Masses section, ids out of order, image
  // flags, a box not starting at 0, and a plain "Atoms" header.
  const std::string p = Path("other.data");
  WriteText(p,
            "title line is ignored\n"
            "\n"
            "   3 atoms   # count\n"
            "1 atom types\n"
            "0 bonds\n"
            "-1.0 1.0 xlo xhi\n"
            "10 12.5 ylo yhi\n"
            "# a comment line\n"
            "0.5 1.5 zlo zhi\n"
            "\n"
            "Masses\n"
            "\n"
            "1 1.0\n"
            "\n"
            "Atoms\n"
            "\n"
            "3 1 0.4 1000 0.0 11 1.0 0 0 1\n"
            "1 1 0.2 1000 -1.0 10 0.5   # first\n"
            "\n"
            "2 1 0.3 1000 0.5 12 1.25\n"
            "\n"
            "Velocities # sphere\n"
            "\n"
            "2 1 2 3 0 0 0\n"
            "1 4 5 6 0 0 0\n"
            "3 7 8 9 0 0 0\n");
  const State s = ReadLammpsData(p);
  ASSERT_EQ(s.packing.size(), 3u);
  EXPECT_EQ(s.packing.box.h()(0, 0), 2.0);
  EXPECT_EQ(s.packing.box.h()(1, 1), 2.5);
  EXPECT_EQ(s.packing.box.h()(2, 2), 1.0);
  EXPECT_EQ(s.packing.radius[0], 0.1);   // id 1
  EXPECT_EQ(s.packing.radius[2], 0.2);   // id 3
  EXPECT_EQ(s.packing.position[0], Vec3(0.0, 0.0, 0.0));   // shifted by (xlo, ylo, zlo)
  EXPECT_EQ(s.packing.position[1], Vec3(1.5, 2.0, 0.75));
  EXPECT_EQ(s.packing.position[2], Vec3(1.0, 1.0, 0.5));
  ASSERT_EQ(s.velocity.size(), 3u);
  EXPECT_EQ(s.velocity[0], Vec3(4, 5, 6));
  EXPECT_EQ(s.velocity[1], Vec3(1, 2, 3));
  EXPECT_TRUE(s.angular_velocity.empty());  // all zero: not stored
}

TEST_F(io, LammpsDataBadInputs) {
  const std::string head = "t\n\n2 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n";
  const std::string a1 = "1 1 0.2 2500 0.1 0.1 0.1\n";
  const std::string p = Path("bad.data");
  WriteText(p, head + a1 + "2 1 nan 2500 0.5 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 11, "non-finite");
  WriteText(p, head + a1 + "2 1 0 2500 0.5 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 11, "diameter must be > 0");
  WriteText(p, head + a1 + "2 1 -0.1 2500 0.5 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 11, "diameter must be > 0");
  WriteText(p, head + a1 + "1 1 0.2 2500 0.5 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 11, "duplicate atom id 1");
  WriteText(p, head + a1 + "2 1 0.2 2500 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 11, "7 columns");
  WriteText(p, head + a1);
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 10, "Atoms section has 1 lines, but the header says 2");
  WriteText(p, head + a1 + "2 1 0.2 2500 0.5 0.5 0.5\n3 1 0.2 2500 0.7 0.5 0.5\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 12, "more lines than the header");
  WriteText(p, "t\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms\n\n" + a1);
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 7, "no 'atoms' line");
  WriteText(p, "t\n\n1 atoms\n0 1 xlo xhi\n0 1 zlo zhi\n\nAtoms\n\n" + a1);
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 7, "no 'ylo yhi' line");
  WriteText(p, "t\n\n1 atoms\n0 1 xlo xhi\n1 0 ylo yhi\n0 1 zlo zhi\n\nAtoms\n\n" + a1);
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 5, "upper bound must exceed");
  WriteText(p, "t\n\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # atomic\n\n1 1 0.1 0.1 0.1\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 8, "atom style 'atomic' is not supported");
  WriteText(p, "t\n\n1 atoms\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n");
  ExpectErrorAt([&] { ReadLammpsData(p); }, p, 6, "no Atoms section");
}

TEST_F(io, LammpsWriterRejectsRotatedCell) {
  State s = PlainState(3, false, false, 24);
  Mat3 h = s.packing.box.h();
  h(1, 0) = 1e-5;  // a not along x
  s.packing.box = Box::FromMatrix(h);
  EXPECT_THROW(WriteLammpsData(s, Path("r.data")), Error);
  EXPECT_THROW(WriteLammpsData(PlainState(3, false, false, 24), Path("r.data"), -1.0), Error);
  EXPECT_TRUE(Files().empty());
}

TEST_F(io, XyzrTable) {
  const std::string p = Path("t.xyzr");
  WriteText(p, "# spheres\n# box 2 3 4\n0.5 0.5 0.5 0.25 # inline comment\n\n1 2 3 0.5\n");
  State s = ReadXyzrTable(p);
  ASSERT_EQ(s.packing.size(), 2u);
  EXPECT_EQ(s.packing.box.h()(1, 1), 3.0);
  EXPECT_EQ(s.packing.position[1], Vec3(1, 2, 3));
  EXPECT_EQ(s.packing.radius[1], 0.5);
  // The caller's box wins over the comment.
  s = ReadXyzrTable(p, Vec3(5, 6, 7));
  EXPECT_EQ(s.packing.box.h()(2, 2), 7.0);
  // Round trip through the table writer.
  WriteState(s, Path("out.txt"), FileFormat::kXyzrTable);
  ExpectGeometryClose(s, ReadAnyState(Path("out.txt")), false);

  WriteText(p, "0.5 0.5 0.5 0.25\n");
  try {
    ReadXyzrTable(p);
    ADD_FAILURE() << "no error without a box";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(p + ": no box"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(ReadXyzrTable(p, Vec3(1, 1, 1)));
  WriteText(p, "# box 1 1 1\n0.5 0.5 0.5 nan\n");
  ExpectErrorAt([&] { ReadXyzrTable(p); }, p, 2, "non-finite");
  WriteText(p, "# box 1 1 1\n0.5 0.5 0.5 -0.1\n");
  ExpectErrorAt([&] { ReadXyzrTable(p); }, p, 2, "radius must be > 0");
  WriteText(p, "# box 1 1 1\n0.5 0.5 0.5\n");
  ExpectErrorAt([&] { ReadXyzrTable(p); }, p, 2, "expected 4 columns");
  WriteText(p, "# box 1 1\n0.5 0.5 0.5 0.1\n");
  ExpectErrorAt([&] { ReadXyzrTable(p); }, p, 1, "three lengths");
}

TEST_F(io, FormatNamesAndExtensions) {
  EXPECT_EQ(FormatFromPath("a/b.jpk"), FileFormat::kNative);
  EXPECT_EQ(FormatFromPath("b.XYZ"), FileFormat::kExtendedXyz);
  EXPECT_EQ(FormatFromPath("b.data"), FileFormat::kLammpsData);
  EXPECT_EQ(FormatFromPath("b.lmp"), FileFormat::kLammpsData);
  EXPECT_EQ(FormatFromPath("b.txt"), FileFormat::kXyzrTable);
  EXPECT_EQ(FormatFromPath("b.dat"), FileFormat::kXyzrTable);
  EXPECT_EQ(FormatFromPath("b.xyzr"), FileFormat::kXyzrTable);
  EXPECT_THROW(FormatFromPath("b.pdb"), Error);
  EXPECT_THROW(FormatFromPath("dir.xyz/file"), Error);
  EXPECT_EQ(FormatFromPath("b.dump"), FileFormat::kLammpsDump);
  EXPECT_EQ(FormatFromPath("b.lammpstrj"), FileFormat::kLammpsDump);
  for (FileFormat f : {FileFormat::kNative, FileFormat::kExtendedXyz, FileFormat::kLammpsData, FileFormat::kXyzrTable,
                       FileFormat::kLammpsDump})
    EXPECT_EQ(ParseFormatName(FormatName(f)), f);
  EXPECT_THROW(ParseFormatName("pdb"), Error);
}

// ------------------------------------------------------------------ LAMMPS dump, VTK

TEST_F(io, LammpsDumpRoundTrip) {
  const State s = PlainState(40, false, false, 31);
  const std::string p = Path("s.dump");
  WriteState(s, p, FileFormat::kLammpsDump);
  const std::string text = ReadText(p);
  EXPECT_EQ(text.rfind("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n40\nITEM: BOX BOUNDS pp pp pp\n0 ", 0), 0u) << text;
  EXPECT_NE(text.find("ITEM: ATOMS id type radius x y z coordination rattler\n1 1 "), std::string::npos);
  ExpectGeometryClose(s, ReadAnyState(p), false);
  EXPECT_EQ(ReadAnyState(p).meta["source"]["format"], "lammps-dump");
  // A triclinic cell: LAMMPS's bounding-box form with the tilts, read back to the same cell
  // (scaled positions xs ys zs too: x = h s).
  const State t = PlainState(40, true, false, 32);
  WriteState(t, p, FileFormat::kLammpsDump);
  EXPECT_NE(ReadText(p).find("ITEM: BOX BOUNDS xy xz yz pp pp pp\n"), std::string::npos);
  // (x - xlo with xlo recomputed from the bounds and tilts: rounding of ~1e-16 of the box length,
  // so positions are compared at the box's scale.)
  auto same_cell = [&](const State& a, const State& b) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) ExpectClose(a.packing.box.h()(r, c), b.packing.box.h()(r, c), "box");
  };
  {
    const State r = ReadAnyState(p);
    same_cell(t, r);
    ASSERT_EQ(r.packing.size(), t.packing.size());
    for (std::size_t i = 0; i < t.packing.size(); ++i)
      EXPECT_LE((r.packing.position[i] - t.packing.position[i]).norm(), 1e-15 * 1.3e-3) << i;
  }
  {
    const Mat3& h = t.packing.box.h();
    std::string text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS xy xz yz pp pp pp\n";
    const double xy = h(0, 1), xz = h(0, 2), yz = h(1, 2);
    char b[400];
    std::snprintf(b, sizeof b, "%.17g %.17g %.17g\n%.17g %.17g %.17g\n0 %.17g %.17g\nITEM: ATOMS id xs ys zs radius\n1 0.25 0.5 0.75 1e-4\n",
                  std::min({0.0, xy, xz, xy + xz}), h(0, 0) + std::max({0.0, xy, xz, xy + xz}), xy, std::min(0.0, yz),
                  h(1, 1) + std::max(0.0, yz), xz, h(2, 2), yz);
    WriteText(p, text + b);
    const State r = ReadAnyState(p);
    same_cell(t, r);
    EXPECT_LE((r.packing.position[0] - h * Vec3(0.25, 0.5, 0.75)).norm(), 1e-15 * 1.3e-3);
  }

  // Coordination and rattler columns from the given contacts; extra columns after them; a
  // reader takes the columns by name, in any order, diameter for radius, ids in any order.
  std::vector<PairContact> contacts(1);
  contacts[0].i = 0;
  contacts[0].j = 2;
  WriteLammpsDump(s, p, contacts, {{"chain", std::vector<double>(40, 0.5)}}, 7);
  const std::string t2 = ReadText(p);
  EXPECT_NE(t2.find("coordination rattler chain\n1 1 "), std::string::npos);
  EXPECT_NE(t2.find(" 1 1 0.5\n2 1 "), std::string::npos);  // particle 1: 1 contact, rattler, chain 0.5
  EXPECT_EQ(ReadLammpsDump(p).meta["timestep"], 7);
  WriteText(p, "ITEM: TIMESTEP\n3\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n-1 1\n0 2\n0 3\n"
               "ITEM: ATOMS x y z diameter type id\n0.5 1 1 0.5 1 9\n-0.5 1 2 0.25 1 4\n");
  const State r = ReadLammpsDump(p);
  ASSERT_EQ(r.packing.size(), 2u);
  EXPECT_EQ(r.packing.box.h()(0, 0), 2.0);
  EXPECT_EQ(r.packing.position[0], Vec3(0.5, 1, 2));  // id 4 first, x - xlo
  EXPECT_EQ(r.packing.radius[0], 0.125);
  EXPECT_EQ(r.packing.radius[1], 0.25);
}

TEST_F(io, LammpsDumpBadInput) {
  const std::string p = Path("bad.dump");
  const std::string head = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\n";
  const std::string box = "ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n";
  struct Case {
    std::string text;
    int line;
    std::string what;
  } cases[] = {
      {"ITEM: TIMESTEP\n", 2, "expected the timestep"},
      {"ITEM: NUMBER OF ATOMS\n1\n", 1, "expected 'ITEM: TIMESTEP'"},
      {head + "ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 1 2\n0 1 0\n0 1 0\n", 8, "no positive extent along x"},
      {head + "ITEM: BOX BOUNDS pp ff pp\n", 5, "fully periodic"},
      {head + "ITEM: BOX BOUNDS pp pp pp\n0 1\n1 1\n", 7, "upper bound"},
      {head + box + "ITEM: ATOMS id x y z\n", 9, "no 'radius'"},
      {head + box + "ITEM: ATOMS id x z radius\n", 9, "no 'y'"},
      {head + box + "ITEM: ATOMS x y z radius\n", 9, "no 'id'"},
      {head + box + "ITEM: ATOMS id x y z radius\n", 10, "truncated"},
      {head + box + "ITEM: ATOMS id x y z radius\n1 0 0 0\n", 10, "expected 5 columns"},
      {head + box + "ITEM: ATOMS id x y z radius\n1 0 0 0 -1\n", 10, "radius must be > 0"},
      {head + box + "ITEM: ATOMS id x y z radius\n1 0 nan 0 1\n", 10, "non-finite"},
      {head + box + "ITEM: ATOMS id x y z radius\n1 0 0 0 1\nITEM: TIMESTEP\n", 11, "multi-frame"},
  };
  for (const Case& c : cases) {
    WriteText(p, c.text);
    ExpectErrorAt([&] { ReadLammpsDump(p); }, p, c.line, c.what);
  }
  WriteText(p, head + "ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 0 0 0 0.1\n");
  EXPECT_NO_THROW(ReadAnyState(p));
}

// The whitespace-separated values of the DataArray Name="name" in a VTK XML file; name
// "<Points>" for the point coordinates.
std::vector<double> VtkArray(const std::string& text, const std::string& name) {
  const std::size_t a = name == "<Points>" ? text.find("<DataArray", text.find(name)) : text.find("Name=\"" + name + "\"");
  if (a == std::string::npos) return {};
  const std::size_t b = text.find('>', a) + 1, e = text.find("</DataArray>", b);
  std::istringstream in(text.substr(b, e - b));
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  return v;
}

TEST_F(io, VtkParticlesContactsAndCollection) {
  State s = PlainState(5, false, false, 41);
  s.packing.position[3] += s.packing.box.h().col(0);  // outside the box: written wrapped
  std::vector<PairContact> c(4);
  const std::pair<std::size_t, std::size_t> pairs[] = {{0, 1}, {0, 2}, {1, 2}, {3, 4}};
  for (std::size_t k = 0; k < 4; ++k) {
    c[k].i = pairs[k].first;
    c[k].j = pairs[k].second;
    c[k].normal_force = 0.5 * (k + 1);
    c[k].overlap = 1e-7 * (k + 1);
    c[k].branch = Vec3(1e-4, 2e-5 * k, -3e-5);
  }
  const std::string pp = Path("particles.vtp"), pc = Path("contacts.vtp");
  WriteVtkParticles(s.packing, c, pp, {{"chain", {1, 0, 1, 0, 0}}});
  const std::string t = ReadText(pp);
  EXPECT_NE(t.find("<VTKFile type=\"PolyData\""), std::string::npos);
  EXPECT_NE(t.find("NumberOfPoints=\"5\" NumberOfVerts=\"5\" NumberOfLines=\"0\""), std::string::npos);
  EXPECT_EQ(VtkArray(t, "coordination"), (std::vector<double>{2, 2, 2, 1, 1}));
  EXPECT_EQ(VtkArray(t, "rattler"), (std::vector<double>{1, 1, 1, 1, 1}));
  EXPECT_EQ(VtkArray(t, "id"), (std::vector<double>{0, 1, 2, 3, 4}));
  EXPECT_EQ(VtkArray(t, "radius"), s.packing.radius);
  EXPECT_EQ(VtkArray(t, "chain"), (std::vector<double>{1, 0, 1, 0, 0}));
  const std::vector<double> x = VtkArray(t, "<Points>");
  ASSERT_EQ(x.size(), 15u);
  const double L = s.packing.box.h()(0, 0);  // round-off of the wrap and of x_i + branch: ulps of L
  EXPECT_NEAR(x[9], s.packing.position[3][0] - L, 1e-15 * L);

  WriteVtkContacts(s.packing, c, pc, {{"sliding", {0, 1, 0, 1}}});
  const std::string u = ReadText(pc);
  EXPECT_NE(u.find("NumberOfPoints=\"8\" NumberOfVerts=\"0\" NumberOfLines=\"4\""), std::string::npos);
  EXPECT_EQ(VtkArray(u, "force"), (std::vector<double>{0.5, 1.0, 1.5, 2.0}));
  EXPECT_EQ(VtkArray(u, "overlap").size(), 4u);
  EXPECT_EQ(VtkArray(u, "j"), (std::vector<double>{1, 2, 2, 4}));
  EXPECT_EQ(VtkArray(u, "offsets"), (std::vector<double>{2, 4, 6, 8}));
  EXPECT_EQ(VtkArray(u, "sliding"), (std::vector<double>{0, 1, 0, 1}));
  const std::vector<double> y = VtkArray(u, "<Points>");
  ASSERT_EQ(y.size(), 24u);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(y[3 * 7 + k] - y[3 * 6 + k], c[3].branch[k], 1e-15 * L);

  WritePvd({{0.64, "step-00/particles.vtp"}, {0.65, "a&b.vtp"}}, Path("sweep.pvd"));
  const std::string v = ReadText(Path("sweep.pvd"));
  EXPECT_NE(v.find("<DataSet timestep=\"0.64000000000000001\" group=\"\" part=\"0\" file=\"step-00/particles.vtp\"/>"),
            std::string::npos) << v;
  EXPECT_NE(v.find("file=\"a&amp;b.vtp\""), std::string::npos);
}

TEST_F(io, VtkAndDumpRejectBadArrays) {
  const State s = PlainState(5, false, false, 43);
  auto expect = [&](const std::function<void()>& fn, const std::string& what) {
    try {
      fn();
      ADD_FAILURE() << "no error, expected " << what;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  const std::string p = Path("x.vtp");
  expect([&] { WriteVtkParticles(s.packing, {}, p, {{"chain", {1, 2}}}); }, "array 'chain' has 2 values for 5 particles");
  expect([&] { WriteVtkParticles(s.packing, {}, p, {{"radius", {1, 2, 3, 4, 5}}}); }, "array 'radius' repeats");
  expect([&] { WriteVtkParticles(s.packing, {}, p, {{"a b", {1, 2, 3, 4, 5}}}); }, "array 'a b' needs a name");
  expect([&] { WriteVtkContacts(s.packing, {}, p, {{"f", {1.0}}}); }, "array 'f' has 1 values for 0 contacts");
  expect([&] { WriteLammpsDump(s, Path("x.dump"), {}, {{"q", {1, 2, 3, 4, NAN}}}); }, "array 'q' has a non-finite value at 4");
  PairContact bad;
  bad.j = 9;
  expect([&] { WriteVtkContacts(s.packing, {bad}, p); }, "contact 0 names a particle >= N = 5");
  expect([&] { WritePvd({}, Path("e.pvd")); }, "no datasets");
  expect([&] { WritePvd({{NAN, "a.vtp"}}, Path("e.pvd")); }, "non-finite time");
  EXPECT_EQ(Files().size(), 0u);  // nothing written
  const State tri = PlainState(5, true, false, 44);
  State lower = tri;  // a cell not in LAMMPS's upper-triangular form
  Mat3 hl = lower.packing.box.h();
  hl(1, 0) = 1e-5;
  lower.packing.box = Box::FromMatrix(hl);
  expect([&] { WriteState(lower, Path("t.dump"), FileFormat::kLammpsDump); }, "upper-triangular");
}

// ------------------------------------------------------------------ atomic writes

TEST_F(io, AtomicWriteLeavesNothingOnFailure) {
  const std::string p = Path("out.txt");
  for (int kind = 0; kind < 3; ++kind) {
    try {
      WriteFileAtomic(p, [&](std::ostream& out) {
        out << "partial content\n";
        if (kind == 0) throw Error("writer gave up");
        if (kind == 1) throw std::runtime_error("something broke");
        out.setstate(std::ios::badbit);  // a stream failure without an exception
      });
      ADD_FAILURE() << "no error, kind " << kind;
    } catch (const Error& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind("cannot write " + p + ": ", 0), 0u) << msg;
      if (kind == 0) EXPECT_NE(msg.find("writer gave up"), std::string::npos) << msg;
      if (kind == 1) EXPECT_NE(msg.find("something broke"), std::string::npos) << msg;
    }
    EXPECT_TRUE(Files().empty()) << "left " << (Files().empty() ? "" : Files()[0]);
  }
}

TEST_F(io, AtomicWriteReplacesOnlyOnSuccess) {
  const std::string p = Path("target.txt");
  WriteText(p, "old\n");
  EXPECT_THROW(WriteFileAtomic(p, [](std::ostream& out) {
                 out << "new\n";
                 throw Error("no");
               }),
               Error);
  EXPECT_EQ(ReadText(p), "old\n");
  EXPECT_EQ(Files(), std::vector<std::string>{"target.txt"});
  WriteFileAtomic(p, [](std::ostream& out) { out << "new\n"; });
  EXPECT_EQ(ReadText(p), "new\n");
  EXPECT_EQ(Files(), std::vector<std::string>{"target.txt"});
}

TEST_F(io, AtomicWriteIntoMissingDirectoryFails) {
  const std::string p = Path("no/such/dir/out.jpk");
  try {
    WriteFileAtomic(p, [](std::ostream& out) { out << "x"; });
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("cannot write " + p + ": ", 0), 0u) << e.what();
  }
  EXPECT_TRUE(Files().empty());
}

// ------------------------------------------------------------------ LAMMPS import (import-lammps)

namespace lammps_import {

std::string G17(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string Head(long long timestep, int n, const std::string& columns, const std::string& box = "pp pp pp\n0 10\n0 10\n0 10\n") {
  return "ITEM: TIMESTEP\n" + std::to_string(timestep) + "\nITEM: NUMBER OF ATOMS\n" + std::to_string(n) +
         "\nITEM: BOX BOUNDS " + box + "ITEM: ATOMS " + columns + "\n";
}

}  // namespace lammps_import

TEST_F(io, LammpsImportFramesColumnsAndIds) {
  using namespace lammps_import;
  // Two frames, shuffled columns and ids; lower bounds not at 0.
  const std::string cols = "vz radius fx y omegaz id type x fy z vx vy fz omegax omegay junk";
  const std::string box = "pp pp pp\n-1 9\n-2 8\n-3 7\n";
  const std::string text =
      Head(100, 3, cols, box) +
      "0 0.5 0 1 0 12 2 1 0 1 0 0 0 0 0 9\n"
      "0 0.5 0 2 0 3 1 2 0 2 0 0 0 0 0 9\n"
      "0 0.5 0 3 0 7 1 3 0 3 0 0 0 0 0 9\n" +
      Head(200, 3, cols, box) +
      "3 0.25 7 1.5 9 12 2 1.25 8 1.75 1 2 -9 4 5 9\n"
      "0 0.5 0 2 0 3 1 2 0 2 0 0 0 0 0 9\n"
      "0 0.75 0 3 0 7 1 3 0 3 0 0 0 0 0 9\n";
  const std::string p = Path("traj.dump");
  WriteText(p, text);
  const LammpsFrame last = ReadLammpsDumpFrame(p);
  EXPECT_EQ(last.frame, 1u);
  EXPECT_EQ(last.frames, 2u);
  EXPECT_EQ(last.timestep, 200);
  EXPECT_EQ(last.ids, (std::vector<std::int64_t>{3, 7, 12}));
  const State& s = last.state;
  ASSERT_EQ(s.packing.size(), 3u);
  EXPECT_EQ(s.packing.box.h()(0, 0), 10.0);
  EXPECT_EQ(s.packing.position[0], Vec3(3, 4, 5));         // id 3: (2, 2, 2) - lo
  EXPECT_EQ(s.packing.position[2], Vec3(2.25, 3.5, 4.75));  // id 12
  EXPECT_EQ(s.packing.radius, (std::vector<double>{0.5, 0.75, 0.25}));
  ASSERT_EQ(s.velocity.size(), 3u);
  EXPECT_EQ(s.velocity[2], Vec3(1, 2, 3));
  EXPECT_EQ(s.angular_velocity[2], Vec3(4, 5, 9));
  ASSERT_EQ(last.force.size(), 3u);
  EXPECT_EQ(last.force[2], Vec3(7, 8, -9));
  EXPECT_EQ(s.meta["lammps"]["types"], nlohmann::json({1, 1, 2}));
  EXPECT_EQ(s.meta["lammps"]["ids"], nlohmann::json({3, 7, 12}));
  EXPECT_EQ(s.meta["lammps"]["ignored_columns"], nlohmann::json({"junk"}));
  EXPECT_EQ(s.meta["source"]["timestep"], 200);
  EXPECT_EQ(s.meta["lammps"]["units"], "si");

  LammpsFrameOptions first;
  first.frame = 0;
  const LammpsFrame f0 = ReadLammpsDumpFrame(p, first);
  EXPECT_EQ(f0.timestep, 100);
  EXPECT_EQ(f0.state.packing.position[2], Vec3(2, 3, 4));
  first.frame = 2;
  ExpectThrowWith([&] { ReadLammpsDumpFrame(p, first); }, "frame 2 asked for, the file has 2 frame(s)");
  // ReadLammpsDump (ReadAnyState of a .dump) stays one-frame.
  ExpectErrorAt([&] { ReadLammpsDump(p); }, p, 13, "multi-frame");

  // cgs: cm, g, s, dyne -> SI; the dump's own ITEM: UNITS is used and must agree with a request.
  LammpsFrameOptions cgs;
  cgs.units = "cgs";
  const LammpsFrame c = ReadLammpsDumpFrame(p, cgs);
  EXPECT_DOUBLE_EQ(c.state.packing.position[0][0], 0.03);
  EXPECT_DOUBLE_EQ(c.state.packing.radius[1], 0.0075);
  EXPECT_DOUBLE_EQ(c.state.velocity[2][1], 0.02);
  EXPECT_DOUBLE_EQ(c.force[2][0], 7e-5);
  EXPECT_EQ(c.state.meta["lammps"]["to_si"]["force_n"], 1e-5);
  WriteText(p, "ITEM: UNITS\ncgs\nITEM: TIME\n0.5\n" + Head(0, 1, "id x y z radius") + "1 1 2 3 0.5\n");
  const LammpsFrame u = ReadLammpsDumpFrame(p);
  EXPECT_EQ(u.units.style, "cgs");
  EXPECT_DOUBLE_EQ(u.state.packing.position[0][2], 0.03);
  LammpsFrameOptions si;
  si.units = "si";
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p, si); }, p, 2, "the dump says units 'cgs'");
  WriteText(p, "ITEM: UNITS\nlj\n" + Head(0, 1, "id x y z radius") + "1 1 2 3 0.5\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 2, "LAMMPS unit style 'lj' is not supported (si, cgs or micro)");
  EXPECT_DOUBLE_EQ(LammpsUnitStyle("micro").Force(), 1e-9);
  EXPECT_DOUBLE_EQ(LammpsUnitStyle("micro").Velocity(), 1.0);
}

TEST_F(io, LammpsImportScaledDiameterAndBoxes) {
  using namespace lammps_import;
  const std::string p = Path("s.dump");
  // Scaled positions times the box lengths (from any lower bound); diameter halves.
  WriteText(p, Head(5, 2, "id diameter xs ys zs", "pp pp pp\n-1 1\n0 4\n2 10\n") + "2 0.5 0.25 0.5 0.75\n1 1 0 1 0.5\n");
  const LammpsFrame f = ReadLammpsDumpFrame(p);
  EXPECT_EQ(f.state.packing.position[1], Vec3(0.5, 2, 6));
  EXPECT_EQ(f.state.packing.position[0], Vec3(0, 4, 4));
  EXPECT_EQ(f.state.packing.radius, (std::vector<double>{0.5, 0.25}));
  // Zero tilts are an orthorhombic box; a nonzero tilt a triclinic cell (the bounds are the
  // cell's bounding box: xz = 0.5 makes lx = 2 - 0.5); a non-periodic boundary is an Error.
  WriteText(p, Head(0, 1, "id x y z radius", "xy xz yz pp pp pp\n0 2 0\n0 3 0\n0 4 0\n") + "1 1 1 1 0.5\n");
  EXPECT_EQ(ReadLammpsDumpFrame(p).state.packing.box.h()(2, 2), 4.0);
  EXPECT_TRUE(ReadLammpsDumpFrame(p).state.packing.box.IsOrthorhombic());
  WriteText(p, Head(0, 1, "id x y z radius", "xy xz yz pp pp pp\n0 2 0\n0 3 0.5\n0 4 0\n") + "1 1 1 1 0.5\n");
  {
    Mat3 want;
    want << 1.5, 0.0, 0.5, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0;
    const LammpsFrame tf = ReadLammpsDumpFrame(p);
    EXPECT_EQ(tf.state.packing.box.h(), want);
    EXPECT_EQ(tf.state.packing.position[0], Vec3(1, 1, 1));
  }
  WriteText(p, Head(0, 1, "id x y z radius", "pp ff pp\n0 1\n0 1\n0 1\n") + "1 0 0 0 0.5\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 5, "boundary 'pp ff pp'");
  // Missing or mixed position columns, partial vectors.
  WriteText(p, Head(0, 1, "id x ys z radius") + "1 0 0 0 0.5\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 9, "mix position kinds");
  WriteText(p, Head(0, 1, "id x y z radius vx vy") + "1 0 0 0 0.5 1 1\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 9, "no 'vz'");
  WriteText(p, Head(0, 2, "id x y z radius") + "1 0 0 0 0.5\n1 1 1 1 0.5\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 11, "duplicate atom id 1 (first on line 10)");
}

TEST_F(io, LammpsImportTruncatedFrames) {
  using namespace lammps_import;
  const std::string p = Path("t.dump");
  const std::string f0 = Head(0, 3, "id x y z radius") + "1 1 1 1 0.5\n2 2 2 2 0.5\n3 3 3 3 0.5\n";
  // The last frame stops after 2 of 3 atom lines: reading it says so; frame 0 still reads.
  WriteText(p, f0 + Head(10, 3, "id x y z radius") + "1 1 1 1 0.5\n2 2 2 2 0.5\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 24,
                "frame 1 (line 13, timestep 10) is truncated: 2 of 3 atom lines (1 missing); --frame 0 reads the frame before it");
  LammpsFrameOptions o;
  o.frame = 0;
  const LammpsFrame r = ReadLammpsDumpFrame(p, o);
  EXPECT_EQ(r.state.packing.size(), 3u);
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("frame 1 (line 13, timestep 10) is truncated"), std::string::npos) << r.notes[0];
  // A frame cut short in the middle of the file (the next TIMESTEP comes early): the later one reads.
  WriteText(p, Head(0, 3, "id x y z radius") + "1 1 1 1 0.5\n" + f0);
  ExpectErrorAt([&] { o.frame = 0, ReadLammpsDumpFrame(p, o); }, p, 11, "1 of 3 atom lines (2 missing)");
  EXPECT_EQ(ReadLammpsDumpFrame(p).frames, 2u);
  // Cut inside the header of a later frame.
  WriteText(p, f0 + "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n");
  ExpectErrorAt([&] { ReadLammpsDumpFrame(p); }, p, 13, "frame 1 (line 13) is truncated inside its header");
  EXPECT_EQ(ReadLammpsDumpFrame(p, LammpsFrameOptions{std::size_t(0), std::nullopt}).state.packing.size(), 3u);
}

TEST_F(io, LammpsImportPairLocalDecomposition) {
  using namespace lammps_import;
  // Four atoms in a 10^3 box; ids 40, 10, 30, 20 -> ranks 3, 0, 2, 1.
  const std::string dump = Path("p.dump");
  const Vec3 x10(1, 1, 1), x20(4, 5, 1), x30(1, 1, 4), x40(9.5, 1, 1);
  auto atom = [&](int id, const Vec3& x, const Vec3& f) {
    return std::to_string(id) + " " + G17(x[0]) + " " + G17(x[1]) + " " + G17(x[2]) + " 3 " + G17(f[0]) + " " +
           G17(f[1]) + " " + G17(f[2]) + "\n";
  };
  // Contacts (ranks): 0-1 (ids 10, 20), branch (3, 4, 0); 0-2 (ids 10, 30), branch (0, 0, 3);
  // 0-3 (ids 10, 40) across the x boundary, branch (-1.5, 0, 0), shift -1.
  const Vec3 n01 = Vec3(3, 4, 0) / 5.0, n02(0, 0, 1), n03(-1, 0, 0);
  const double a01 = 0.7303, a02 = 1.25e-3, a03 = 2.5;
  const Vec3 t01 = 0.31 * Vec3(-0.8, 0.6, 0) + 0.17 * Vec3(0, 0, 1), t02(0.01, -0.02, 0), t03(0, 0.3, 0);
  // Force on j of each contact: a n + t. Rows name the pair in either order; the row's forces
  // are on patom1: normal part fx fy fz, tangential part p1 p2 p3.
  const Vec3 fj01 = a01 * n01 + t01, fj02 = a02 * n02 + t02, fj03 = a03 * n03 + t03;
  std::vector<Vec3> f(4, Vec3::Zero());  // per rank
  f[1] += fj01, f[0] -= fj01, f[2] += fj02, f[0] -= fj02, f[3] += fj03, f[0] -= fj03;
  WriteText(dump, Head(7, 4, "id x y z radius fx fy fz") + atom(40, x40, f[3]) + atom(10, x10, f[0]) +
                      atom(30, x30, f[2]) + atom(20, x20, f[1]));
  LammpsFrame frame = ReadLammpsDumpFrame(dump);
  auto row = [&](int id1, int id2, const Vec3& fn1, const Vec3& ft1, double dist) {
    return std::to_string(id1) + " " + std::to_string(id2) + " " + G17(dist) + " " + G17(fn1[0]) + " " + G17(fn1[1]) +
           " " + G17(fn1[2]) + " " + G17(ft1[0]) + " " + G17(ft1[1]) + " " + G17(ft1[2]) + "\n";
  };
  const std::string local = Path("p.local");
  auto entries = [](int n) {
    return "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ENTRIES\n" + std::to_string(n) +
           "\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n"
           "ITEM: ENTRIES c_a[1] c_a[2] c_b[1] c_b[2] c_b[3] c_b[4] c_b[5] c_b[6] c_b[7]\n";
  };
  const std::vector<std::string> columns = {"patom1", "patom2", "dist", "fx", "fy", "fz", "p1", "p2", "p3"};
  WriteText(local, "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n0\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n"
                   "ITEM: ENTRIES c_a[1] c_a[2] c_b[1] c_b[2] c_b[3] c_b[4] c_b[5] c_b[6] c_b[7]\n" +
                   entries(4) +
                   row(20, 10, a01 * n01, t01, 5.0) +                 // patom1 = j: force on j as is
                   row(10, 30, -a02 * n02, -t02, 3.0) +               // patom1 = i: force on i = -(on j)
                   row(20, 30, Vec3::Zero(), Vec3::Zero(), 4.0) +     // inside the cutoff, no force: skipped
                   row(40, 10, a03 * n03, t03, 1.5));
  const PairLocalSummary sum = ReadLammpsPairLocal(local, frame, columns);
  EXPECT_EQ(sum.rows, 4u);
  EXPECT_EQ(sum.contacts, 3u);
  EXPECT_EQ(sum.skipped, 1u);
  EXPECT_TRUE(sum.tangential);
  EXPECT_LE(sum.force_mismatch, 1e-15);
  const std::vector<Contact>& c = frame.state.contacts;
  ASSERT_EQ(c.size(), 3u);
  const double an[3] = {a01, a02, a03};
  const Vec3 tn[3] = {t01, t02, t03};
  const Vec3 shift[3] = {Vec3::Zero(), Vec3::Zero(), Vec3(-1, 0, 0)};
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(c[k].i, 0);
    EXPECT_EQ(c[k].j, k + 1);
    const double scale = std::hypot(an[k], tn[k].norm());
    EXPECT_LE(std::fabs(c[k].normal_force - an[k]), 1e-15 * scale) << k << ": " << c[k].normal_force;
    EXPECT_LE((c[k].tangential + tn[k]).norm(), 1e-15 * scale) << k << ": " << c[k].tangential.transpose();  // on i
    EXPECT_EQ(c[k].shift, shift[k]);
  }
  EXPECT_EQ(frame.state.meta["lammps"]["pair_local"]["contacts"], 3);

  // Without p1..p3 the rows are normal forces only; the file's own names are used when no
  // meanings are given.
  WriteText(local, "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n"
                   "ITEM: ENTRIES patom1 patom2 fx fy fz\n20 10 " + G17(fj01[0]) + " " + G17(fj01[1]) + " " + G17(fj01[2]) + "\n");
  const PairLocalSummary s1 = ReadLammpsPairLocal(local, frame);
  EXPECT_FALSE(s1.tangential);
  ASSERT_EQ(frame.state.contacts.size(), 1u);
  EXPECT_LE(std::fabs(frame.state.contacts[0].normal_force - a01), 1e-15 * fj01.norm());
  EXPECT_LE((frame.state.contacts[0].tangential + t01).norm(), 1e-15 * fj01.norm());

  // A purely normal force (frictionless LAMMPS) leaves no tangential round-off behind.
  const Vec3 pure = -a01 * Vec3(3.0 / 5.0, 4.0 / 5.0, 0);  // on patom1 = id 10 = i
  WriteText(local, "ITEM: TIMESTEP\n7\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS pp pp pp\n0 10\n0 10\n0 10\n"
                   "ITEM: ENTRIES patom1 patom2 fx fy fz\n10 20 " + G17(pure[0]) + " " + G17(pure[1]) + " " + G17(pure[2]) + "\n");
  ReadLammpsPairLocal(local, frame);
  ASSERT_EQ(frame.state.contacts.size(), 1u);
  EXPECT_EQ(frame.state.contacts[0].tangential, Vec3::Zero());
  EXPECT_LE(std::fabs(frame.state.contacts[0].normal_force - a01), 1e-15 * a01);

  // Bad rows: unknown id, dist from another geometry, repeated pair, no frame at the timestep,
  // unnamed columns.
  auto bad = [&](int n, const std::string& rows, int line, const std::string& what,
                 const std::vector<std::string>& names = {"patom1", "patom2", "dist", "fx", "fy", "fz", "p1", "p2", "p3"}) {
    WriteText(local, entries(n) + rows);
    ExpectErrorAt([&] { ReadLammpsPairLocal(local, frame, names); }, local, line, what);
  };
  bad(1, row(20, 99, n01, t01, 5.0), 10, "patom2 = 99: no atom with this id");
  bad(1, row(20, 10, n01, t01, 5.1), 10, "dist 5.0999999999999996 m but the dump's positions are 5 m apart");
  bad(2, row(20, 10, n01, t01, 5.0) + row(10, 20, n01, t01, 5.0), 11, "pair 10 20 given twice (first on line 10)");
  bad(1, row(20, 10, n01, t01, 5.0), 9, "unknown pair/local column 'c_a[1]'", {});
  bad(1, row(20, 10, n01, t01, 5.0), 9, "no 'fz'", {"patom1", "patom2", "dist", "fx", "fy", "-", "p1", "p2", "p3"});
  bad(1, row(20, 10, n01, t01, 5.0), 9, "8 column meanings given for 9", {"patom1", "patom2", "dist", "fx", "fy", "fz", "p1", "p2"});
  frame.timestep = 8;
  ExpectThrowWith([&] { ReadLammpsPairLocal(local, frame, columns); }, "no frame at timestep 8");
}

}  // namespace
}  // namespace jampack
