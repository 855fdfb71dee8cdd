#pragma once
// `spectral_corr batch PAIRS -o OUTDIR`: many pairs, each shape's work done once (batch.cpp).
namespace sc_cli {
/// The batch command; argv[0] is "batch". Returns the exit status (see its --help).
int batch_main(int argc, char** argv);
}  // namespace sc_cli
