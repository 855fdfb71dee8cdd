#pragma once
/// \file spectral_corr.h
/// \brief Umbrella header: everything a user of the library needs.

#include <spectral_corr/affinity.h>
#include <spectral_corr/alignment.h>
#include <spectral_corr/assignment.h>
#include <spectral_corr/candidates.h>
#include <spectral_corr/dense_map.h>
#include <spectral_corr/eigensolver.h>
#include <spectral_corr/evaluation.h>
#include <spectral_corr/exceptions.h>
#include <spectral_corr/geodesics.h>
#include <spectral_corr/knn.h>
#include <spectral_corr/map_io.h>
#include <spectral_corr/match_many.h>
#include <spectral_corr/mds.h>
#include <spectral_corr/mesh_checks.h>
#include <spectral_corr/mesh_io.h>
#include <spectral_corr/orientation.h>
#include <spectral_corr/pipeline.h>
#include <spectral_corr/prepared_shape.h>
#include <spectral_corr/procedural_meshes.h>
#include <spectral_corr/sampling.h>
#include <spectral_corr/shape_cache.h>
#include <spectral_corr/types.h>
#include <spectral_corr/visualization.h>
