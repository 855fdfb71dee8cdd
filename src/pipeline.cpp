// The pipeline wiring (match) is implemented here; see include/spectral_corr/pipeline.h.
