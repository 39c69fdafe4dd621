#pragma once
// Internal helpers for the text readers and writers of src/io (not part of the public API):
// whole-file reading, line iteration with line numbers, tokenising and strict number parsing.
// Every parse error is a jampack::Error "path:line: what is wrong".
#include "jampack/core/error.h"
#include "jampack/core/packing.h"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace jampack::io_detail {

// Whole file as a string; Error "path: cannot open/read ..." on failure.
std::string ReadWholeFile(const std::string& path);

// Iterates over the lines of a file held in memory, counting line numbers from 1.
class LineReader {
 public:
  // hint_truncation: errors on an unterminated last line suggest the file was cut short (for
  // formats whose writer always ends every line, like the native one).
  LineReader(std::string path, std::string text, bool hint_truncation = false)
      : path_(std::move(path)), text_(std::move(text)), hint_truncation_(hint_truncation) {}
  // Next line without its '\n'; false at the end of the text. `terminated` tells whether the line
  // ended with '\n' (false only for an unterminated last line).
  bool Next(std::string_view* line, bool* terminated = nullptr);
  bool AtEnd() const { return pos_ >= text_.size(); }
  int line_number() const { return line_; }
  const std::string& path() const { return path_; }
  // Error at the current line (or at an explicit line).
  [[noreturn]] void Fail(const std::string& what) const;
  [[noreturn]] void FailAt(int line, const std::string& what) const;

 private:
  std::string path_;
  std::string text_;  // std::string keeps a '\0' after the last byte, which strtod relies on
  bool hint_truncation_ = false;
  std::size_t pos_ = 0;
  int line_ = 0;
  bool terminated_ = true;  // whether the current line ended with '\n'
};

// Splits on blanks (space, tab, '\r'). Views point into `line`.
std::vector<std::string_view> Tokens(std::string_view line);
// `line` without a '#' comment and without surrounding blanks.
std::string_view StripComment(std::string_view line);
std::string_view Trim(std::string_view s);

// Strict parsers: the whole token must be a number. ParseFinite rejects NaN and infinities.
// `what` names the field in the error message, e.g. "radius of particle 3".
double ParseFinite(const LineReader& in, std::string_view token, const std::string& what);
std::int64_t ParseInt(const LineReader& in, std::string_view token, const std::string& what);
// A count: a non-negative integer.
std::size_t ParseCount(const LineReader& in, std::string_view token, const std::string& what);

// printf-style formatting of doubles.
std::string HexDouble(double v);  // "%a": exact
std::string Dec17(double v);      // "%.17g": round-trips through strtod

std::string Quote(std::string_view s);  // 'token' for messages, shortened if long

// Physical plausibility of what a reader found (ranges in core/limits.h): every radius within
// [kMinRadius, kMaxRadius], box lengths within [kMinBoxLength, kMaxBoxLength] and the packing
// fraction at most kMaxStatePhi. A corrupted number (a radius exponent off by a few digits)
// gives one "path:line: ..." error instead of a state that later commands take for a packing.
class PlausibilityCheck {
 public:
  // A radius just parsed from the current line of `in`; `who` names it ("particle 3").
  void Radius(const LineReader& in, double r, const std::string& who);
  // After all particles: `box_line` is the file line of the box (0 if it did not come from the
  // file: then `box_source` names where, e.g. "--box").
  void Finish(const std::string& path, const Packing& p, int box_line,
              const std::string& box_source = std::string()) const;
  // The same ranges for a writer (every file we write can be read back): false and a reason.
  static bool Plausible(const Packing& p, std::string* why);

 private:
  double max_r_ = 0.0;
  int max_line_ = 0;
  std::string max_who_;
};

}  // namespace jampack::io_detail
