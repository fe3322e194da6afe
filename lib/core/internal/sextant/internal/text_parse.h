// Helpers shared by Sextant's text readers (COLMAP, Bundler, PLY headers, camera and pose lists):
// lines with their numbers, fields with checked parsing, rotations from quaternions.
// Every failure throws InputError "name:line: what was expected".
#pragma once

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <istream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "sextant/core/error.h"

namespace sextant::internal {

// Normalizes (qw, qx, qy, qz); empty message on success, else what is wrong.
inline std::string MakeRotation(double qw, double qx, double qy, double qz,
                                Eigen::Quaterniond* out) {
  const Eigen::Quaterniond q(qw, qx, qy, qz);
  const double norm = q.norm();
  if (!std::isfinite(norm)) return "the quaternion is not finite";
  if (norm < 1e-12) return "the quaternion has zero norm";
  *out = Eigen::Quaterniond(q.coeffs() / norm);
  return {};
}

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

inline std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

// Shortens a token for an error message so a binary blob does not flood the terminal.
inline std::string Quote(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  out.append(token.substr(0, kMax));
  if (token.size() > kMax) out += "...";
  return out + "'";
}

template <typename T>
bool ParseNumber(std::string_view token, T* value) {
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  if (ec != std::errc() || ptr != end) return false;
  if constexpr (std::is_floating_point_v<T>) return std::isfinite(*value);
  return true;
}

class LineReader {
 public:
  LineReader(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}

  // The next physical line (without its end-of-line characters); false at the end.
  bool NextRaw(std::string_view* line) {
    if (!std::getline(in_, buffer_)) return false;
    ++line_number_;
    std::string_view view = buffer_;
    if (!view.empty() && view.back() == '\r') view.remove_suffix(1);
    *line = view;
    return true;
  }
  // The next line that is neither blank nor a '#' comment; false at the end.
  bool NextData(std::string_view* line) {
    while (NextRaw(line)) {
      const std::string_view trimmed = Trim(*line);
      if (!trimmed.empty() && trimmed.front() != '#') return true;
    }
    return false;
  }

  std::size_t line_number() const { return line_number_; }
  const std::string& name() const { return name_; }
  [[noreturn]] void Fail(const std::string& what) const {
    ThrowInputError(name_, line_number_, what);
  }

 private:
  std::istream& in_;
  std::string name_;
  std::string buffer_;
  std::size_t line_number_ = 0;
};

// `token` as a number of type T (a finite floating-point value, or an integer in T's range),
// or a failure at the reader's line naming what was expected.
template <typename T>
T NumberField(const LineReader& reader, std::string_view token, std::string_view what) {
  T value = 0;
  if (!ParseNumber(token, &value)) {
    if constexpr (std::is_floating_point_v<T>) {
      reader.Fail("expected " + std::string(what) + " (a finite number), got " + Quote(token));
    } else {
      reader.Fail("expected " + std::string(what) + " (an integer" +
                  (std::is_signed_v<T> ? "" : " >= 0") + " in range), got " + Quote(token));
    }
  }
  return value;
}

// The whitespace-separated fields of one line, consumed in order.
class Fields {
 public:
  Fields(const LineReader& reader, std::string_view line) : reader_(reader), line_(line) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsSpace(line[i])) ++i;
      const std::size_t start = i;
      while (i < line.size() && !IsSpace(line[i])) ++i;
      if (i > start) tokens_.push_back(line.substr(start, i - start));
    }
  }

  std::size_t Remaining() const { return tokens_.size() - next_; }
  bool AtEnd() const { return next_ == tokens_.size(); }

  std::string_view Token(std::string_view what) {
    if (AtEnd()) reader_.Fail("expected " + std::string(what) + ", but the line ends");
    return tokens_[next_++];
  }
  // A finite floating-point value.
  double Double(std::string_view what) { return NumberField<double>(reader_, Token(what), what); }
  template <typename T>
  T Integer(std::string_view what) {
    return NumberField<T>(reader_, Token(what), what);
  }
  // Everything from the next field to the end of the line, trimmed (names with spaces).
  std::string_view Rest(std::string_view what) {
    const std::string_view first = Token(what);
    next_ = tokens_.size();
    return Trim(line_.substr(static_cast<std::size_t>(first.data() - line_.data())));
  }
  void ExpectEnd(std::string_view after) const {
    if (!AtEnd()) {
      reader_.Fail("unexpected " + Quote(tokens_[next_]) + " after " + std::string(after));
    }
  }

 private:
  const LineReader& reader_;
  std::string_view line_;
  std::vector<std::string_view> tokens_;
  std::size_t next_ = 0;
};

// Whitespace-separated tokens across lines (bundle.out), each with the line it came from.
class TokenReader {
 public:
  TokenReader(std::istream& in, std::string name) : lines_(in, std::move(name)) {}

  // False at the end of the file.
  bool Next(std::string_view* token) {
    while (pos_ >= line_.size() || OnlySpaceLeft()) {
      std::string_view line;
      if (!lines_.NextRaw(&line)) return false;
      line_ = line;
      pos_ = 0;
    }
    while (IsSpace(line_[pos_])) ++pos_;
    const std::size_t start = pos_;
    while (pos_ < line_.size() && !IsSpace(line_[pos_])) ++pos_;
    *token = line_.substr(start, pos_ - start);
    return true;
  }
  std::string_view Token(std::string_view what) {
    std::string_view token;
    if (!Next(&token)) lines_.Fail("expected " + std::string(what) + ", but the file ends");
    return token;
  }
  double Double(std::string_view what) { return NumberField<double>(lines_, Token(what), what); }
  template <typename T>
  T Integer(std::string_view what) {
    return NumberField<T>(lines_, Token(what), what);
  }
  // The rest of the current line, or the next line when the current one is used up.
  std::string_view Line(std::string_view what) {
    if (pos_ < line_.size() && !OnlySpaceLeft()) {
      const std::string_view rest = line_.substr(pos_);
      pos_ = line_.size();
      return rest;
    }
    std::string_view line;
    if (!lines_.NextRaw(&line))
      lines_.Fail("expected " + std::string(what) + ", but the file ends");
    line_ = line;
    pos_ = line_.size();
    return line;
  }
  [[noreturn]] void Fail(const std::string& what) const { lines_.Fail(what); }

 private:
  bool OnlySpaceLeft() const {
    for (std::size_t i = pos_; i < line_.size(); ++i) {
      if (!IsSpace(line_[i])) return false;
    }
    return true;
  }

  LineReader lines_;
  std::string_view line_;
  std::size_t pos_ = 0;
};

}  // namespace sextant::internal
