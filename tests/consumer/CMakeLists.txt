# A tiny outside project that uses an installed spectral_corr through find_package.
cmake_minimum_required(VERSION 3.16)
project(spectral_corr_consumer LANGUAGES CXX)
find_package(spectral_corr REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE spectral_corr::spectral_corr)
