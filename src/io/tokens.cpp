/// \file io/tokens.cpp
/// \brief Tokens and numbers of the text formats: std::from_chars, never strtod (which would
/// follow LC_NUMERIC).

#include "tokens.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

namespace spectral_corr::io {

std::string shown(std::string_view token) {
  std::string s(token.substr(0, 40));
  for (char& c : s)
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  return "'" + s + (token.size() > 40 ? "...'" : "'");
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

NumberParse parse_double(std::string_view t, double& value) {
  std::string_view body = t;
  if (!body.empty() && (body.front() == '+' || body.front() == '-')) body.remove_prefix(1);
  if (body.empty() || body.size() > 400) return NumberParse::not_a_number;
  if (body.front() == 'n' || body.front() == 'N' || body.front() == 'i' || body.front() == 'I') {
    const std::string low = lower(std::string(body.substr(0, 16)));
    if (low == "nan" || low == "inf" || low == "infinity" || low.rfind("nan(", 0) == 0) return NumberParse::non_finite;
    return NumberParse::not_a_number;
  }
  bool digit = false;
  for (const char c : body) {
    if (std::isdigit(static_cast<unsigned char>(c))) digit = true;
    else if (c != '.' && c != 'e' && c != 'E' && c != '+' && c != '-') return NumberParse::not_a_number;
  }
  if (!digit) return NumberParse::not_a_number;
  // from_chars: locale-independent (strtod would follow LC_NUMERIC)
  const char* first = t.data();
  const char* last = t.data() + t.size();
  if (*first == '+') ++first;
  if (first == last || *first == '+' || (*first == '-' && t.front() == '+')) return NumberParse::not_a_number;
  const auto r = std::from_chars(first, last, value, std::chars_format::general);
  if (r.ptr != last) return NumberParse::not_a_number;
  if (r.ec == std::errc::result_out_of_range) {  // overflow is non-finite, underflow is (close to) zero
    std::int64_t exponent = 0;
    const char* e = std::find_if(first, last, [](char c) { return c == 'e' || c == 'E'; });
    if (e != last) std::from_chars(e + 1 + (e + 1 < last && e[1] == '+'), last, exponent);
    if (exponent > 0) return NumberParse::non_finite;
    value = 0.0;
  } else if (r.ec != std::errc()) {
    return NumberParse::not_a_number;
  }
  if (!std::isfinite(value)) return NumberParse::non_finite;
  if (std::abs(value) > static_cast<double>(std::numeric_limits<float>::max()))
    return NumberParse::out_of_float_range;
  return NumberParse::ok;
}

bool parse_int(std::string_view t, std::int64_t& value) {
  if (t.empty() || t.size() > 20) return false;
  if (t.front() == '+') t.remove_prefix(1);
  const auto r = std::from_chars(t.data(), t.data() + t.size(), value);
  return r.ec == std::errc() && r.ptr == t.data() + t.size();
}

double coordinate(const Ctx& ctx, std::string_view token, std::size_t vertex, std::size_t line) {
  double v = 0.0;
  switch (parse_double(token, v)) {
    case NumberParse::ok: return v;
    case NumberParse::non_finite:
      ctx.invalid(cat("vertex ", vertex, " has a non-finite coordinate ", shown(token), " (line ", line, ")"));
    case NumberParse::out_of_float_range:
      ctx.invalid(cat("vertex ", vertex, " coordinate ", shown(token), " is outside the float range (line ", line,
                      ")"));
    case NumberParse::not_a_number: break;
  }
  ctx.io(cat("vertex ", vertex, ": ", shown(token), " is not a number (line ", line, ")"));
}

void append_tokens(std::string& out, const std::vector<std::string_view>& tok, std::size_t b, std::size_t e) {
  for (std::size_t i = b; i < e; ++i) {
    if (i > b) out.push_back(' ');
    out.append(tok[i].data(), tok[i].size());
  }
  out.push_back('\n');
}

}  // namespace spectral_corr::io
