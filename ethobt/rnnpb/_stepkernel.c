/* The RNNPB step loops, compiled: eqs. (1)-(2) forward and the deltas of eqs. (5)-(8).
 *
 * ethobt/rnnpb/kernel.py calls these through ctypes; network.py holds the numpy loops they
 * replace and their documentation (docs/reproduction-rnnpb.md, "The compiled step kernel").
 * Each network's steps run back to back, so its two weight matrices (about 20 KB) stay in
 * the L1 cache; each layer is a register-blocked product of at most 6 rows by 16 columns,
 * with the bias, the tanh or the slope 1 - t^2 applied before the result leaves registers.
 * Weights are padded with zero columns to a multiple of 16 by the caller.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

typedef float v8 __attribute__((vector_size(32)));
typedef int vi8 __attribute__((vector_size(32)));

#define INLINE static inline __attribute__((always_inline))
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi" /* the v8 helpers are always inlined */
#endif

/* Rows per register block: 6 rows x 2 vectors of 8 = 12 accumulators of 16 registers. */
#define ROWS 6

#define CAT_(f, s) f##s
#define CAT(f, s) CAT_(f, s)
#define NAME(f) CAT(f, SUFFIX)

/* With GCC on x86-64, a second copy for AVX2 + FMA, chosen at run time. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define HAVE_AVX2_COPY 1
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#define SUFFIX _avx2
#include "_stepkernel_loops.h"
#undef SUFFIX
#pragma GCC pop_options
#endif
#define SUFFIX _generic
#include "_stepkernel_loops.h"
#undef SUFFIX

#define ARGS_F int K, int L, int S, int O, int H, int io, int OP, int HP, const float *w_in, \
    const float *bias_h, const float *w_out, const float *bias_o, float *t_out, float *t_hid, \
    float *t_in
#define ARGS_B int K, int L, int S, int O, int H, int io, int OP, int HP, const float *back_in, \
    const float *back_out, const float *err, const float *t_out, const float *t_hid, \
    float *d_out, float *d_hid

static int simd_allowed = 1;

/* Allow (1) or forbid (0) the AVX2 + FMA copy, e.g. to test the generic one. */
void rnnpb_allow_simd(int allow) { simd_allowed = allow; }

/* 1 where the AVX2 + FMA copy runs, 0 where the generic one does. */
int rnnpb_simd(void) {
#ifdef HAVE_AVX2_COPY
    return simd_allowed && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
    return 0;
#endif
}

#ifdef HAVE_AVX2_COPY
#define DISPATCH(f, ...) (rnnpb_simd() ? f##_avx2(__VA_ARGS__) : f##_generic(__VA_ARGS__))
#else
#define DISPATCH(f, ...) f##_generic(__VA_ARGS__)
#endif

void rnnpb_forward(ARGS_F) {
    DISPATCH(rnnpb_forward, K, L, S, O, H, io, OP, HP, w_in, bias_h, w_out, bias_o, t_out, t_hid,
             t_in);
}

void rnnpb_backward(ARGS_B) {
    DISPATCH(rnnpb_backward, K, L, S, O, H, io, OP, HP, back_in, back_out, err, t_out, t_hid,
             d_out, d_hid);
}

/* A module, so that setuptools builds and installs it like any extension; kernel.py finds
 * its file and loads the two functions above with ctypes. */
static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_stepkernel",
                                    "The compiled RNNPB step loops (ethobt.rnnpb.kernel).", -1,
                                    NULL};

PyMODINIT_FUNC PyInit__stepkernel(void) { return PyModule_Create(&module); }
