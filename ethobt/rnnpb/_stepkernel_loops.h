/* The step loops of _stepkernel.c, included once per instruction set with NAME(f) giving
 * each function its suffix (_avx2, _generic). */
INLINE v8 NAME(splat)(float x) { return (v8){x, x, x, x, x, x, x, x}; }
INLINE v8 NAME(load8)(const float *p) { v8 v; memcpy(&v, p, sizeof v); return v; }
INLINE v8 NAME(select8)(vi8 m, v8 a, v8 b) { return (v8)(((vi8)a & m) | ((vi8)b & ~m)); }
INLINE v8 NAME(clamp8)(v8 x, float c) {
    v8 hi = NAME(splat)(c), lo = NAME(splat)(-c);
    x = NAME(select8)(x > hi, hi, x);
    return NAME(select8)(x < lo, lo, x);
}

/* tanh(x) ~ x P(x^2) / Q(x^2) on [-9, 9], max abs error 3.3e-7 in float32; the
 * coefficients are our own least-squares fit (kernel.py: RATIONAL_TANH_P, _Q). */
INLINE v8 NAME(tanh8)(v8 x) {
    x = NAME(clamp8)(x, 9.0f);
    v8 z = x * x;
    v8 p = (((1.3663212783399104e-08f * z + 2.0831808718114846e-05f) * z
             + 0.003509125958462494f) * z + 0.133924257300069f) * z + 0.9999999832248366f;
    v8 q = (((7.902856911726208e-07f * z + 0.0003307772182938515f) * z
             + 0.025928489216891493f) * z + 0.4672574437838305f) * z + 1.0f;
    return NAME(clamp8)(x * p / q, 1.0f);
}

/* One layer for R <= ROWS rows:
 *   acc = inp[r, :n_in] @ w[:n_in, :np] (+ bias[r, :np]) (+ add[r, :n_add] on the first columns)
 *   out[r, :n] = tanh(acc)            when slope_of is NULL (forward, eqs. 1-2)
 *   out[r, :n] = acc * (1 - t[r]^2)   with t = slope_of (backward, eqs. 5-8)
 * Row strides: inp n_in, bias np, add n_add, out and slope_of n. */
INLINE void NAME(layer_rows)(int R, const float *inp, int n_in, const float *w, int np,
                       const float *bias, const float *add, int n_add,
                       const float *slope_of, float *out, int n) {
    for (int c = 0; c < np && c < n; c += 16) {
        v8 a0[ROWS], a1[ROWS];
        for (int r = 0; r < R; r++) {
            a0[r] = bias ? NAME(load8)(bias + r * np + c) : NAME(splat)(0.0f);
            a1[r] = bias ? NAME(load8)(bias + r * np + c + 8) : NAME(splat)(0.0f);
        }
        for (int i = 0; i < n_in; i++) {
            v8 w0 = NAME(load8)(w + (size_t)i * np + c), w1 = NAME(load8)(w + (size_t)i * np + c + 8);
            for (int r = 0; r < R; r++) {
                v8 x = NAME(splat)(inp[r * n_in + i]);
                a0[r] += x * w0;
                a1[r] += x * w1;
            }
        }
        int m = n - c < 16 ? n - c : 16;
        for (int r = 0; r < R; r++) {
            v8 r0 = a0[r], r1 = a1[r];
            if (add && c < n_add) {
                float t[16] = {0};
                for (int j = c; j < n_add && j < c + 16; j++) t[j - c] = add[r * n_add + j];
                r0 += NAME(load8)(t);
                r1 += NAME(load8)(t + 8);
            }
            if (slope_of) {
                const float *row = slope_of + r * n + c;
                float t[16] = {0};
                if (m < 16) row = memcpy(t, row, (size_t)m * sizeof(float));
                v8 s0 = NAME(load8)(row), s1 = NAME(load8)(row + 8);
                r0 *= 1.0f - s0 * s0;
                r1 *= 1.0f - s1 * s1;
            } else {
                r0 = NAME(tanh8)(r0);
                r1 = NAME(tanh8)(r1);
            }
            float t[16];
            memcpy(t, &r0, 32);
            memcpy(t + 8, &r1, 32);
            memcpy(out + r * n + c, t, (size_t)m * sizeof(float));
        }
    }
}

/* Dispatch with R a compile-time constant, so the accumulators live in registers. */
INLINE void NAME(layer)(int rows, const float *inp, int n_in, const float *w, int np,
                  const float *bias, const float *add, int n_add, const float *slope_of,
                  float *out, int n) {
    for (int r0 = 0; r0 < rows; r0 += ROWS) {
        int R = rows - r0 < ROWS ? rows - r0 : ROWS;
        const float *b = bias ? bias + r0 * np : NULL, *a = add ? add + r0 * n_add : NULL;
        const float *s = slope_of ? slope_of + r0 * n : NULL;
        const float *x = inp + r0 * n_in;
        float *o = out + r0 * n;
        switch (R) {
        case 1: NAME(layer_rows)(1, x, n_in, w, np, b, a, n_add, s, o, n); break;
        case 2: NAME(layer_rows)(2, x, n_in, w, np, b, a, n_add, s, o, n); break;
        case 3: NAME(layer_rows)(3, x, n_in, w, np, b, a, n_add, s, o, n); break;
        case 4: NAME(layer_rows)(4, x, n_in, w, np, b, a, n_add, s, o, n); break;
        case 5: NAME(layer_rows)(5, x, n_in, w, np, b, a, n_add, s, o, n); break;
        default: NAME(layer_rows)(ROWS, x, n_in, w, np, b, a, n_add, s, o, n); break;
        }
    }
}

/* Eqs. (1)-(2) closed loop on the tanh forms (network.py: forward). Shapes: w_in (K, O, HP),
 * bias_h (K, S, HP), w_out (K, H, OP), bias_o (K, S, OP), t_out (L, K, S, O) with step 0
 * set, t_hid (L-1, K, S, H). With t_in (L-1, K, S, O) non-NULL the joint inputs are forced:
 * its first io columns hold the demonstration and the context columns are copied here. */
void NAME(rnnpb_forward)(int K, int L, int S, int O, int H, int io, int OP, int HP,
                          const float *w_in, const float *bias_h, const float *w_out,
                          const float *bias_o, float *t_out, float *t_hid, float *t_in) {
    for (int k = 0; k < K; k++) {
        for (int n = 1; n < L; n++) {
            float *prev = t_out + ((size_t)(n - 1) * K + k) * S * O;
            float *hid = t_hid + ((size_t)(n - 1) * K + k) * S * H;
            float *out = t_out + ((size_t)n * K + k) * S * O;
            const float *inp = prev;
            if (t_in) {
                float *forced = t_in + ((size_t)(n - 1) * K + k) * S * O;
                for (int s = 0; s < S; s++)
                    memcpy(forced + s * O + io, prev + s * O + io, (size_t)(O - io) * sizeof(float));
                inp = forced;
            }
            NAME(layer)(S, inp, O, w_in + (size_t)k * O * HP, HP, bias_h + (size_t)k * S * HP,
                  NULL, 0, NULL, hid, H);
            NAME(layer)(S, hid, H, w_out + (size_t)k * H * OP, OP, bias_o + (size_t)k * S * OP,
                  NULL, 0, NULL, out, O);
        }
    }
}

/* The deltas of eqs. (5)-(8) backwards in time (network.py: backward), negated and /4 as
 * there. Shapes: back_in (K, H, OP), back_out (K, O, HP), err (L-1, K, S, io), t_out
 * (L, K, S, O), t_hid (L-1, K, S, H); writes d_out (L-1, K, S, O), d_hid (L-1, K, S, H). */
void NAME(rnnpb_backward)(int K, int L, int S, int O, int H, int io, int OP, int HP,
                           const float *back_in, const float *back_out, const float *err,
                           const float *t_out, const float *t_hid, float *d_out, float *d_hid) {
    for (int k = 0; k < K; k++) {
        for (int j = L - 2; j >= 0; j--) {
            size_t step = (size_t)j * K + k;
            float *dout = d_out + step * S * O, *dhid = d_hid + step * S * H;
            int n_in = j < L - 2 ? H : 0; /* no later step after the last one */
            const float *later = n_in ? d_hid + (step + K) * S * H : dhid;
            NAME(layer)(S, later, n_in, back_in + (size_t)k * H * OP, OP, NULL, err + step * S * io,
                  io, t_out + (step + K) * S * O, dout, O);
            NAME(layer)(S, dout, O, back_out + (size_t)k * O * HP, HP, NULL, NULL, 0,
                  t_hid + step * S * H, dhid, H);
        }
    }
}

