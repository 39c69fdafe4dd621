#include "text.h"

#include "jampack/core/limits.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

namespace jampack::io_detail {

std::string ReadWholeFile(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    throw Error(path + ": cannot open: " + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw Error(path + ": cannot open: is a directory");
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream s;
  s << f.rdbuf();
  if (f.bad()) throw Error(path + ": read error");
  return s.str();
}

bool LineReader::Next(std::string_view* line, bool* terminated) {
  if (pos_ >= text_.size()) return false;
  const std::size_t nl = text_.find('\n', pos_);
  const std::size_t end = nl == std::string::npos ? text_.size() : nl;
  *line = std::string_view(text_).substr(pos_, end - pos_);
  terminated_ = nl != std::string::npos;
  if (terminated) *terminated = terminated_;
  pos_ = nl == std::string::npos ? text_.size() : nl + 1;
  ++line_;
  return true;
}

void LineReader::Fail(const std::string& what) const {
  if (hint_truncation_ && !terminated_) FailAt(line_, what + " (the file ends mid-line: truncated?)");
  FailAt(line_, what);
}

void LineReader::FailAt(int line, const std::string& what) const {
  throw Error(path_ + ":" + std::to_string(line) + ": " + what);
}

namespace {
bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r'; }
}  // namespace

std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsBlank(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !IsBlank(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsBlank(s.back())) s.remove_suffix(1);
  return s;
}

std::string_view StripComment(std::string_view line) {
  const std::size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  return Trim(line);
}

std::string Quote(std::string_view s) {
  if (s.size() > 40) return "'" + std::string(s.substr(0, 37)) + "...'";
  return "'" + std::string(s) + "'";
}

double ParseFinite(const LineReader& in, std::string_view token, const std::string& what) {
  // strtod needs a terminated string; numbers longer than the buffer are malformed anyway.
  char buf[128];
  if (token.empty() || token.size() >= sizeof buf)
    in.Fail("malformed number " + Quote(token) + " for " + what);
  std::memcpy(buf, token.data(), token.size());
  buf[token.size()] = '\0';
  char* end = nullptr;
  const double v = std::strtod(buf, &end);  // parses decimal and C99 hexfloats alike
  if (end != buf + token.size()) in.Fail("malformed number " + Quote(token) + " for " + what);
  if (!std::isfinite(v)) in.Fail("non-finite value " + Quote(token) + " for " + what);
  return v;
}

std::int64_t ParseInt(const LineReader& in, std::string_view token, const std::string& what) {
  char buf[32];
  if (token.empty() || token.size() >= sizeof buf)
    in.Fail("malformed integer " + Quote(token) + " for " + what);
  std::memcpy(buf, token.data(), token.size());
  buf[token.size()] = '\0';
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(buf, &end, 10);
  if (end != buf + token.size() || errno == ERANGE)
    in.Fail("malformed integer " + Quote(token) + " for " + what);
  return v;
}

std::size_t ParseCount(const LineReader& in, std::string_view token, const std::string& what) {
  const std::int64_t v = ParseInt(in, token, what);
  if (v < 0) in.Fail(what + " must not be negative (got " + std::string(token) + ")");
  return static_cast<std::size_t>(v);
}

std::string HexDouble(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}

std::string Dec17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

namespace {
std::string G6(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// "box length ... is outside the accepted range ..." for the first bad box length, else empty.
std::string BoxLengthProblem(const Packing& p) {
  const Vec3 L = p.box.Lengths();
  for (int k = 0; k < 3; ++k)
    if (!(L[k] >= limits::kMinBoxLength && L[k] <= limits::kMaxBoxLength))
      return "box length " + G6(L[k]) + " m is outside the accepted range [" + G6(limits::kMinBoxLength) + ", " +
             G6(limits::kMaxBoxLength) + "] m";
  return std::string();
}
}  // namespace

void PlausibilityCheck::Radius(const LineReader& in, double r, const std::string& who) {
  if (!(r >= limits::kMinRadius && r <= limits::kMaxRadius))
    in.Fail(who + ": radius " + G6(r) + " m is outside the accepted range [" + G6(limits::kMinRadius) + ", " +
            G6(limits::kMaxRadius) + "] m (corrupted number, or not SI units?)");
  if (r > max_r_) {
    max_r_ = r;
    max_line_ = in.line_number();
    max_who_ = who;
  }
}

bool PlausibilityCheck::Plausible(const Packing& p, std::string* why) {
  for (std::size_t i = 0; i < p.size(); ++i)
    if (!(p.radius[i] >= limits::kMinRadius && p.radius[i] <= limits::kMaxRadius)) {
      *why = "particle " + std::to_string(i) + ": radius " + G6(p.radius[i]) + " m is outside the accepted range [" +
             G6(limits::kMinRadius) + ", " + G6(limits::kMaxRadius) + "] m";
      return false;
    }
  const std::string box = BoxLengthProblem(p);
  if (!box.empty()) {
    *why = box;
    return false;
  }
  if (!(p.PackingFraction() <= limits::kMaxStatePhi)) {
    *why = "packing fraction " + G6(p.PackingFraction()) + " is above " + G6(limits::kMaxStatePhi) +
           " (physically impossible; readers refuse it)";
    return false;
  }
  return true;
}

void PlausibilityCheck::Finish(const std::string& path, const Packing& p, int box_line,
                               const std::string& box_source) const {
  const std::string box_at = box_line > 0 ? path + ":" + std::to_string(box_line) : path + " (" + box_source + ")";
  const std::string box = BoxLengthProblem(p);
  if (!box.empty()) throw Error(box_at + ": " + box);
  const double phi = p.PackingFraction();
  if (!(phi <= limits::kMaxStatePhi)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4g", phi);
    std::string m = (max_line_ > 0 ? path + ":" + std::to_string(max_line_) : box_at) +
                    ": physically impossible state: packing fraction " + buf + " (sphere volumes / box volume) is above " +
                    G6(limits::kMaxStatePhi);
    if (max_line_ > 0)
      m += "; the largest radius is " + G6(max_r_) + " m (" + max_who_ + ", this line), the box at " + box_at;
    throw Error(m);
  }
}

}  // namespace jampack::io_detail
