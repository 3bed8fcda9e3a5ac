// Integer grey-level moments of one row segment, the inner loop of the blob detector's
// centroid (blob_detector.cc): sum v, sum v x, sum v x^2 over x = a, a + 1, ...
//
// SSE2 (the x86-64 baseline) takes 16 pixels a step: psadbw for the sum, pmaddwd of
// the grey levels widened to 16 bits with x and x^2 for the others. A segment of a blob
// is short (tens of pixels), so its last partial step is a masked full-width load when
// the row has 16 readable bytes left, not a scalar tail. Other targets, and x beyond
// the 16-bit range of x^2, take the scalar loop.
#pragma once

#include <cstdint>
#include <cstdlib>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ocelli {

struct RowMomentSums {
  int64_t s0 = 0, s1 = 0, s2 = 0;
};

// Scalar reference; q[0..n) are the pixels at x = a .. a + n - 1.
inline RowMomentSums RowMomentsScalar(const uint8_t* q, int n, int a) {
  int64_t s0 = 0, s1 = 0, s2 = 0;
  for (int k = 0; k < n; ++k) {
    const int64_t x = a + k, v = q[k];
    s0 += v;
    s1 += v * x;
    s2 += v * x * x;
  }
  return {s0, s1, s2};
}

// As RowMomentsScalar; `readable` >= n is how many bytes from q may be loaded (the rest
// of the image row), which lets the last partial step use one masked load.
inline RowMomentSums RowMoments(const uint8_t* q, int n, int a, int readable) {
#if defined(__SSE2__)
  // |x| <= 180: x^2 fits int16 and a pmaddwd pair 2 * 255 * 180^2 fits int32.
  if (n <= 0 || std::abs(a) > 180 || std::abs(a + n) > 180) return RowMomentsScalar(q, n, a);
  const __m128i zero = _mm_setzero_si128();
  const __m128i lane = _mm_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7);
  const __m128i eight = _mm_set1_epi16(8);
  __m128i acc0 = zero, acc1 = zero, acc2 = zero;
  auto step = [&](__m128i v, int k) {
    acc0 = _mm_add_epi64(acc0, _mm_sad_epu8(v, zero));
    const __m128i v_lo = _mm_unpacklo_epi8(v, zero), v_hi = _mm_unpackhi_epi8(v, zero);
    const __m128i x_lo = _mm_add_epi16(_mm_set1_epi16(static_cast<int16_t>(a + k)), lane);
    const __m128i x_hi = _mm_add_epi16(x_lo, eight);
    acc1 =
        _mm_add_epi32(acc1, _mm_add_epi32(_mm_madd_epi16(v_lo, x_lo), _mm_madd_epi16(v_hi, x_hi)));
    acc2 = _mm_add_epi32(acc2, _mm_add_epi32(_mm_madd_epi16(v_lo, _mm_mullo_epi16(x_lo, x_lo)),
                                             _mm_madd_epi16(v_hi, _mm_mullo_epi16(x_hi, x_hi))));
  };
  int k = 0;
  for (; k + 16 <= n; k += 16) step(_mm_loadu_si128(reinterpret_cast<const __m128i*>(q + k)), k);
  RowMomentSums tail;
  const int left = n - k;
  if (left > 0) {
    if (readable - k >= 16) {
      // Lanes 0 .. left-1 kept: compare the lane index with `left` (both < 128).
      const __m128i idx = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      const __m128i keep = _mm_cmplt_epi8(idx, _mm_set1_epi8(static_cast<char>(left)));
      step(_mm_and_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(q + k)), keep), k);
    } else {
      tail = RowMomentsScalar(q + k, left, a + k);
    }
  }
  // The lanes added in the registers, not stored and loaded back one by one: with
  // |x| <= 180, |sum v x| <= 255 * 32,580 and sum v x^2 <= 255 * 3,920,460 (under half of
  // int32's range) hold in int32, and so do the lanes' partial sums.
  const __m128i s12 = _mm_add_epi32(_mm_unpacklo_epi32(acc1, acc2), _mm_unpackhi_epi32(acc1, acc2));
  const __m128i s12_sum = _mm_add_epi32(s12, _mm_shuffle_epi32(s12, _MM_SHUFFLE(1, 0, 3, 2)));
  int64_t s0;
  _mm_storel_epi64(reinterpret_cast<__m128i*>(&s0),
                   _mm_add_epi64(acc0, _mm_unpackhi_epi64(acc0, acc0)));
  tail.s0 += s0;
  tail.s1 += _mm_cvtsi128_si32(s12_sum);
  tail.s2 += _mm_cvtsi128_si32(_mm_shuffle_epi32(s12_sum, _MM_SHUFFLE(1, 1, 1, 1)));
  return tail;
#else
  (void)readable;
  return RowMomentsScalar(q, n, a);
#endif
}

// Sum of q[0..n): psadbw 16 pixels a step, the last partial step masked when `readable`
// bytes may be loaded, else scalar.
inline int64_t RowSum(const uint8_t* q, int n, int readable) {
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  __m128i acc = zero;
  int k = 0;
  for (; k + 16 <= n; k += 16) {
    acc = _mm_add_epi64(
        acc, _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(q + k)), zero));
  }
  int64_t tail = 0;
  const int left = n - k;
  if (left > 0) {
    if (readable - k >= 16) {
      const __m128i idx = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      const __m128i keep = _mm_cmplt_epi8(idx, _mm_set1_epi8(static_cast<char>(left)));
      acc = _mm_add_epi64(
          acc,
          _mm_sad_epu8(
              _mm_and_si128(_mm_loadu_si128(reinterpret_cast<const __m128i*>(q + k)), keep), zero));
    } else {
      for (; k < n; ++k) tail += q[k];
    }
  }
  alignas(16) int64_t s[2];
  _mm_store_si128(reinterpret_cast<__m128i*>(s), acc);
  return s[0] + s[1] + tail;
#else
  (void)readable;
  int64_t s = 0;
  for (int k = 0; k < n; ++k) s += q[k];
  return s;
#endif
}

}  // namespace ocelli
