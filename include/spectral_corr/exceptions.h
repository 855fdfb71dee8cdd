#pragma once
/// \file exceptions.h
/// \brief The three exception types every stage throws. Messages say what, where and which value.

#include <stdexcept>
#include <string>

namespace spectral_corr {

/// Input that violates a documented precondition (bad mesh, bad option value).
struct InvalidInputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// A file that cannot be read, parsed or written.
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A numerical procedure that failed (factorization, eigensolver, non-finite result).
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace spectral_corr
