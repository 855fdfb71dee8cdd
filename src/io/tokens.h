#pragma once
/// \file io/tokens.h
/// \brief Internal to read_mesh (not installed): lines, tokens and locale-independent numbers of
/// the text formats (and of the PLY header).

#include "raw_mesh.h"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace spectral_corr::io {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

/// The whitespace-separated tokens of \p line (views into it), into \p out (cleared first).
inline void split(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t b = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > b) out.push_back(line.substr(b, i - b));
  }
}

/// A token quoted for an error message: at most 40 characters, unprintable ones as '?'.
std::string shown(std::string_view token);

/// ASCII lower case.
std::string lower(std::string s);

enum class NumberParse { ok, not_a_number, non_finite, out_of_float_range };

/// Strict decimal number: [sign] digits [. digits] [e [sign] digits]; nan/inf are reported as
/// non-finite, values beyond the float range as out_of_float_range. Locale-independent.
NumberParse parse_double(std::string_view t, double& value);

/// Strict decimal integer with an optional sign, at most 20 characters. Locale-independent.
bool parse_int(std::string_view t, std::int64_t& value);

/// Parse a coordinate of vertex \p vertex (0-based) on line \p line, or throw the right error.
/// \throw InvalidInputError non-finite or beyond the float range; IoError not a number
double coordinate(const Ctx& ctx, std::string_view token, std::size_t vertex, std::size_t line);

/// Append tokens [b, e) of \p tok joined by spaces, then a newline.
void append_tokens(std::string& out, const std::vector<std::string_view>& tok, std::size_t b, std::size_t e);

/// Line reader with '#' comments optionally stripped, lines trimmed and empty lines skipped.
class Lines {
 public:
  /// \param comments  strip everything from a '#' to the end of its line
  /// \param copy      when given, every line returned is appended to it (with a newline)
  Lines(std::string_view data, bool comments, std::string* copy = nullptr)
      : data_(data), comments_(comments), copy_(copy) {
    if (copy_) {
      copy_->clear();
      copy_->reserve(data.size());
    }
  }
  /// Next non-empty line; false at end of data.
  bool next(std::string_view& line) {
    while (pos_ < data_.size()) {
      std::size_t e = data_.find('\n', pos_);
      if (e == std::string_view::npos) e = data_.size();
      std::string_view l = data_.substr(pos_, e - pos_);
      pos_ = e + 1;
      ++number_;
      if (comments_) {
        const std::size_t h = l.find('#');
        if (h != std::string_view::npos) l = l.substr(0, h);
      }
      l = trim(l);
      if (!l.empty()) {
        line = l;
        if (copy_) copy_->append(l.data(), l.size()).push_back('\n');
        return true;
      }
    }
    return false;
  }
  /// 1-based number of the line last returned.
  std::size_t number() const { return number_; }
  /// Bytes not yet read.
  std::size_t remaining() const { return pos_ < data_.size() ? data_.size() - pos_ : 0; }

 private:
  std::string_view data_;
  bool comments_;
  std::string* copy_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

}  // namespace spectral_corr::io
