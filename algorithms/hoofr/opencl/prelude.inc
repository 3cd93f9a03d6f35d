// The thin macro header under HOOFR's device kernels (kernels.inc): the kernels are written in a
// plain C subset (no vector types, no OpenCL-only built-ins outside these macros), so that a
// CUDA unit can compile the same text with the second branch (not yet built or tested: the
// project has no CUDA toolchain). Included as a raw string before the kernels.
R"PRELUDE(
#if defined(__OPENCL_VERSION__)
/* Same float operation order as the scalar C++ code: no fused multiply-add contraction, so the
   Hessian score is bit-identical to the CPU's (hoofr.md section 2.9). */
#pragma OPENCL FP_CONTRACT OFF
#if defined(cl_khr_fp64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real_t;
#define HAVE_REAL64 1
#else
typedef float real_t;
#define HAVE_REAL64 0
#endif
#define KERNEL __kernel
#define GLOBAL __global
#define LOCAL __local
#define CONST_G __global const
#define BARRIER() barrier(CLK_LOCAL_MEM_FENCE)
#define GID0 ((int)get_global_id(0))
#define GID1 ((int)get_global_id(1))
#define ATOMIC_INC(p) atomic_inc(p)
#define POPCOUNT(x) ((int)popcount((uint)(x)))
#define FLOORF(x) floor(x)
#define ROUNDF(x) round(x)
#define ATAN2R(y, x) atan2((y), (x))
#define FLOORR(x) floor(x)
#define FABSF(x) fabs(x)
#define DEVICE_FN
typedef long i64_t;
#elif defined(__CUDACC__)
#define KERNEL extern "C" __global__
#define GLOBAL
#define LOCAL __shared__
#define CONST_G const
#define BARRIER() __syncthreads()
#define GID0 ((int)(blockIdx.x * blockDim.x + threadIdx.x))
#define GID1 ((int)(blockIdx.y * blockDim.y + threadIdx.y))
#define ATOMIC_INC(p) atomicAdd((p), 1u)
#define POPCOUNT(x) __popc((unsigned)(x))
#define FLOORF(x) floorf(x)
#define ROUNDF(x) roundf(x)
#define ATAN2R(y, x) atan2((y), (x))
#define FLOORR(x) floor(x)
#define FABSF(x) fabsf(x)
#define DEVICE_FN __device__ static inline
typedef double real_t;
#define HAVE_REAL64 1
typedef unsigned char uchar;
typedef unsigned short ushort;
typedef unsigned int uint;
typedef long long i64_t;
#endif
)PRELUDE"
