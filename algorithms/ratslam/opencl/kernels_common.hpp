#pragma once
// The thin macro header of RatSLAM's device kernels. The kernel sources (kernels.hpp) are written
// in a plain C subset — no OpenCL vector types, no OpenCL built-ins other than the ones below,
// local memory only as fixed-size arrays declared in a kernel body, work-group sizes fixed at
// build time — so that a CUDA unit can compile the same text after its own prelude:
//
//   #define KERNEL extern "C" __global__        #define GLOBAL              #define LOCAL __shared__
//   #define LID ((int)threadIdx.x)              #define LSIZE ((int)blockDim.x)
//   #define GROUP ((int)blockIdx.x)             #define GID ((int)(blockIdx.x * blockDim.x + threadIdx.x))
//   #define SYNC() __syncthreads()              #define POS_INF __int_as_float(0x7f800000)
//   #define FN __device__ static                typedef unsigned char uchar;
//   typedef unsigned int u32; typedef long long i64;
//
// Exactness: FP_CONTRACT is off so that a*b+c is two roundings, as on the host (x86-64 without
// -mfma), and the kernels repeat the scalar blocks' order of operations wherever a result feeds a
// decision, so the device gives the cpu block's bits (tests/ratslam_opencl checks it).
namespace adequa::ratslam::ocl_kernels {

inline constexpr const char* kOpenClPrelude = R"CLC(
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#pragma OPENCL FP_CONTRACT OFF
#define KERNEL __kernel
#define GLOBAL __global
#define LOCAL __local
#define LID ((int)get_local_id(0))
#define LSIZE ((int)get_local_size(0))
#define GROUP ((int)get_group_id(0))
#define GID ((int)get_global_id(0))
/* Work-group barrier that also orders global memory (the kernels that use it run as one group). */
#define SYNC() barrier(CLK_LOCAL_MEM_FENCE | CLK_GLOBAL_MEM_FENCE)
#define POS_INF INFINITY
/* Helper functions: __device__ under CUDA. */
#define FN
typedef unsigned int u32;
typedef long i64;
)CLC";

}  // namespace adequa::ratslam::ocl_kernels
