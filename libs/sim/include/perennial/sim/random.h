#pragma once
// Portable pseudo-random numbers. std::mt19937_64 is portable but the std distributions are not
// (each standard library draws its own way), and the simulator must give the same bytes on every
// machine, so the generator and its distributions are written here: SplitMix64 to seed and hash,
// xoshiro256** to stream, Box-Muller (with the library's libm) for normals.
#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace perennial::sim {

// SplitMix64 finalizer: a bijective mix of 64 bits (for hashing ids into random draws).
inline constexpr std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A hash of several words, order-sensitive: the seed of one stream (landmark, frame, camera, ...).
inline constexpr std::uint64_t HashWords(std::initializer_list<std::uint64_t> words) {
  std::uint64_t h = 0x6a09e667f3bcc908ULL;
  for (std::uint64_t w : words) h = Mix64(h ^ Mix64(w));
  return h;
}

// Uniform in [0, 1) from the top 53 bits.
inline double UnitFromBits(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * (1.0 / 9007199254740992.0);
}

// xoshiro256** (Blackman and Vigna), seeded through SplitMix64.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (std::uint64_t& s : state_) {
      seed += 0x9e3779b97f4a7c15ULL;
      s = Mix64(seed);
    }
  }

  std::uint64_t Next() {
    const std::uint64_t result = Rotl(state_[1] * 5, 7) * 9;
    const std::uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = Rotl(state_[3], 45);
    return result;
  }

  double Uniform() { return UnitFromBits(Next()); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Uniform integer in [0, n), n > 0 (Lemire's multiply-shift; the bias is below 2^-32 for the
  // n used here, far under any statistic the simulator promises).
  std::uint32_t Below(std::uint32_t n) {
    return static_cast<std::uint32_t>(((Next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }
  bool Bernoulli(double p) { return Uniform() < p; }

  // Standard normal by Box-Muller; the second value of each pair is kept for the next call.
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u1 = Uniform();
    while (u1 <= 0.0) u1 = Uniform();
    const double u2 = Uniform();
    const double radius = std::sqrt(-2.0 * std::log(u1));
    const double angle = 2.0 * 3.14159265358979323846 * u2;
    spare_ = radius * std::sin(angle);
    has_spare_ = true;
    return radius * std::cos(angle);
  }
  double Normal(double mean, double stddev) { return mean + stddev * Normal(); }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t state_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Zero-mean, unit-variance smooth noise: a sum of three sinusoids of random wavelength and phase
// (the variance is 1 averaged over time or over the phases).
class SmoothNoise {
 public:
  SmoothNoise(Rng& rng, double min_wavelength, double max_wavelength) {
    for (int i = 0; i < 3; ++i) {
      omega_[i] = 2.0 * 3.14159265358979323846 / rng.Uniform(min_wavelength, max_wavelength);
      phase_[i] = rng.Uniform(0.0, 2.0 * 3.14159265358979323846);
    }
  }
  double operator()(double x) const {
    double sum = 0.0;
    for (int i = 0; i < 3; ++i) sum += std::sin(omega_[i] * x + phase_[i]);
    return sum * std::sqrt(2.0 / 3.0);
  }

 private:
  double omega_[3];
  double phase_[3];
};

}  // namespace perennial::sim
