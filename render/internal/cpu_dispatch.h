#ifndef IBR_RENDER_INTERNAL_CPU_DISPATCH_H_
#define IBR_RENDER_INTERNAL_CPU_DISPATCH_H_

// How render/ builds a kernel for AVX2 beside the baseline (internal to
// render/; the blend's rows and the rasteriser's blocks use it).
//
// The kernel is written once, marked [[gnu::always_inline]], and compiled
// twice by two thin wrappers that call it: a plain one (any x86-64: SSE2)
// and one marked [[gnu::target("avx2")]], which exists where IBR_AVX2_BUILD
// is 1. The caller takes the AVX2 wrapper where CpuHasAvx2(). A kernel with
// intrinsics of its own for AVX2 is a template on `bool kAvx2`.
//
// The target attribute reaches only what is inlined into the wrapper, so
// what the kernel calls in its loops is always_inline too, and an OpenMP
// region stays outside the wrappers (GCC outlines a region, for the target
// of the function it is written in, before inlining): the region's loop
// calls a wrapper per row or block. Neither build uses FMA: the same
// operations, rounded alike, give the same output on every machine.

#if defined(__x86_64__) && defined(__GNUC__)
#define IBR_AVX2_BUILD 1
#else
#define IBR_AVX2_BUILD 0
#endif

namespace ibr {

// Whether this CPU runs the AVX2 builds (checked once).
inline bool CpuHasAvx2() {
#if IBR_AVX2_BUILD
  static const bool has_avx2 = __builtin_cpu_supports("avx2");
  return has_avx2;
#else
  return false;
#endif
}

}  // namespace ibr

#endif  // IBR_RENDER_INTERNAL_CPU_DISPATCH_H_
