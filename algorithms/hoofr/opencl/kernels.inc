// HOOFR's device kernels (extraction, stereo and Hamming matching, vocabulary words), plain C
// over the macros of prelude.inc. Each kernel repeats the arithmetic of the scalar C++ code in
// algorithms/hoofr/ operation for operation, so that results are bit-identical (the tests in
// tests/hoofr_opencl/ check it); the comments name the function each one mirrors.
R"KERNELS(
/* ---- Pyramid: HoofrExtractor::build_pyramid (cv::resize INTER_LINEAR on 8-bit images).
   OpenCV's fixed-point arithmetic: 11-bit coefficients per column and row (tables computed on
   the host, ocl_extractor.cpp), horizontal sums h = a0*S[x] + a1*S[x+1], then
   (((b0*(h0>>4))>>16) + ((b1*(h1>>4))>>16) + 2) >> 2. Table layout per level:
   xofs[dw], xalpha[2 dw], yofs[dh], yalpha[2 dh]. */
KERNEL void hoofr_resize(CONST_G uchar* src, int src_off, int sw, int sh, GLOBAL uchar* dst, int dst_off, int dw, int dh,
                         CONST_G int* tab, int tab_off) {
  int x = GID0, y = GID1;
  if (x >= dw || y >= dh) return;
  CONST_G int* xofs = tab + tab_off;
  CONST_G int* xa = xofs + dw;
  CONST_G int* yofs = xa + 2 * dw;
  CONST_G int* ya = yofs + dh;
  int sy = yofs[y];
  int r0 = sy < 0 ? 0 : (sy > sh - 1 ? sh - 1 : sy);
  int r1 = sy + 1 < 0 ? 0 : (sy + 1 > sh - 1 ? sh - 1 : sy + 1);
  int sx = xofs[x];
  int sx1 = sx + 1 > sw - 1 ? sw - 1 : sx + 1;
  int a0 = xa[2 * x], a1 = xa[2 * x + 1];
  CONST_G uchar* s0 = src + src_off + r0 * sw;
  CONST_G uchar* s1 = src + src_off + r1 * sw;
  int h0 = s0[sx] * a0 + s0[sx1] * a1;
  int h1 = s1[sx] * a0 + s1[sx1] * a1;
  int b0 = ya[2 * y], b1 = ya[2 * y + 1];
  int v = (((b0 * (h0 >> 4)) >> 16) + ((b1 * (h1 >> 4)) >> 16) + 2) >> 2;
  dst[dst_off + y * dw + x] = (uchar)v;
}

/* ---- FAST-9 on the 16-pixel circle of radius 3 (cv::FAST TYPE_9_16): a pixel is a corner when
   9 contiguous circle pixels are all brighter than v + t or all darker than v - t. Its score is
   OpenCV's: the largest t' for which it still is one, i.e. max over the 16 arcs of
   min over the arc of (v - p) or of (p - v), minus 1. Non-corners and the 3-pixel border get 0. */
KERNEL void hoofr_fast(CONST_G uchar* img, int off, int w, int h, int threshold, GLOBAL int* score, int score_off) {
  int x = GID0, y = GID1;
  if (x >= w || y >= h) return;
  int s = 0;
  if (x >= 3 && y >= 3 && x < w - 3 && y < h - 3) {
    const int cx[16] = {0, 1, 2, 3, 3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1};
    const int cy[16] = {3, 3, 2, 1, 0, -1, -2, -3, -3, -3, -2, -1, 0, 1, 2, 3};
    CONST_G uchar* p = img + off + y * w + x;
    int v = p[0];
    /* Early rejection, exact: any 9 contiguous circle pixels include at least 2 of the 4 compass
       pixels (0, 4, 8, 12), so a corner has 2 of them beyond the threshold on the same side. */
    int c0 = v - (int)p[3 * w], c4 = v - (int)p[3], c8 = v - (int)p[-3 * w], c12 = v - (int)p[-3];
    int dark = (c0 > threshold) + (c4 > threshold) + (c8 > threshold) + (c12 > threshold);
    int bright = (-c0 > threshold) + (-c4 > threshold) + (-c8 > threshold) + (-c12 > threshold);
    if (dark < 2 && bright < 2) {
      score[score_off + y * w + x] = 0;
      return;
    }
    int d[16];
    uint dm = 0u, bm = 0u;
    for (int k = 0; k < 16; ++k) {
      d[k] = v - (int)p[cy[k] * w + cx[k]];
      dm |= (uint)(d[k] > threshold) << k;
      bm |= (uint)(-d[k] > threshold) << k;
    }
    /* Corner test on the circular 16-bit masks: 9 contiguous set bits. */
    uint d2 = dm | (dm << 16), b2 = bm | (bm << 16), dr = d2, br = b2;
    for (int j = 1; j < 9; ++j) {
      dr &= d2 >> j;
      br &= b2 >> j;
    }
    if (dr == 0u && br == 0u) {
      score[score_off + y * w + x] = 0;
      return;
    }
    int best = 0;
    for (int k = 0; k < 16; ++k) {
      int mn = 1000, mx = -1000;
      for (int j = 0; j < 9; ++j) {
        int e = d[(k + j) & 15];
        mn = e < mn ? e : mn;
        mx = e > mx ? e : mx;
      }
      if (mn > best) best = mn;
      if (-mx > best) best = -mx;
    }
    if (best > threshold) s = best - 1;
  }
  score[score_off + y * w + x] = s;
}

/* ---- Non-maximum suppression of cv::FAST (a corner survives when its score is strictly above
   its 8 neighbours'), restricted to the edgeThreshold border of HoofrExtractor::detect_level.
   Survivors are appended as (x, y, score); the host sorts them by the total order of hoofr.md
   section 2.9, so the append order does not matter. */
KERNEL void hoofr_nms(CONST_G int* score, int score_off, int w, int h, int edge, GLOBAL int* cand, int cand_off, int cap,
                      GLOBAL uint* count, int level) {
  int x = GID0, y = GID1;
  if (x >= w || y >= h) return;
  if (x < edge || y < edge || x >= w - edge || y >= h - edge) return;
  if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) return;
  CONST_G int* c = score + score_off + y * w + x;
  int s = c[0];
  if (s <= 0) return;
  if (!(s > c[-w - 1] && s > c[-w] && s > c[-w + 1] && s > c[-1] && s > c[1] && s > c[w - 1] && s > c[w] && s > c[w + 1])) return;
  uint i = ATOMIC_INC(&count[level]);
  if ((int)i < cap) {
    cand[cand_off + 3 * (int)i] = x;
    cand[cand_off + 3 * (int)i + 1] = y;
    cand[cand_off + 3 * (int)i + 2] = s;
  }
}

/* ---- hessian_response: R = Dxx*Dyy - Dxy^2 over the 7x7 window, kernels taps k[0..48] = Gxx,
   k[49..97] = Gyy, k[98..146] = Gxy, accumulated row by row in the CPU's order. */
KERNEL void hoofr_hessian(CONST_G uchar* img, int off, int w, CONST_G int* pts, int first, int n, CONST_G float* k,
                          GLOBAL float* out) {
  int i = GID0;
  if (i >= n) return;
  i += first;
  int x = pts[2 * i], y = pts[2 * i + 1];
  float dxx = 0.0f, dyy = 0.0f, dxy = 0.0f;
  for (int v = -3; v <= 3; ++v) {
    CONST_G uchar* row = img + off + (y + v) * w + x;
    int r = (v + 3) * 7;
    for (int u = -3; u <= 3; ++u) {
      float p = (float)row[u];
      dxx += k[r + u + 3] * p;
      dyy += k[49 + r + u + 3] * p;
      dxy += k[98 + r + u + 3] * p;
    }
  }
  out[i] = dxx * dyy - dxy * dxy;
}

/* ---- cv::integral (CV_32S, (W+1)x(H+1), first row and column 0): row prefix sums, then
   column prefix sums. */
KERNEL void hoofr_integral_rows(CONST_G uchar* img, int off, int w, int h, GLOBAL int* I) {
  int y = GID0;
  if (y > h) return;
  int stride = w + 1;
  if (y == 0) {
    for (int x = 0; x <= w; ++x) I[x] = 0;
    return;
  }
  CONST_G uchar* row = img + off + (y - 1) * w;
  int acc = 0;
  I[y * stride] = 0;
  for (int x = 0; x < w; ++x) {
    acc += row[x];
    I[y * stride + x + 1] = acc;
  }
}

KERNEL void hoofr_integral_cols(GLOBAL int* I, int w, int h) {
  int x = GID0;
  if (x > w) return;
  int stride = w + 1;
  int acc = 0;
  for (int y = 1; y <= h; ++y) {
    acc += I[y * stride + x];
    I[y * stride + x] = acc;
  }
}

/* HoofrExtractor::sample: the integer mean of a square box per pattern point, from the
   integral image. pat = the 49 (dx, dy, sigma) of one scale and orientation. */
DEVICE_FN void hoofr_sample(CONST_G int* I, int stride, CONST_G float* pat, float x, float y, int* out) {
  for (int p = 0; p < 49; ++p) {
    float px = x + pat[3 * p], py = y + pat[3 * p + 1], s = pat[3 * p + 2];
    int x0 = (int)FLOORF(px - s + 0.5f), x1 = (int)FLOORF(px + s + 0.5f);
    int y0 = (int)FLOORF(py - s + 0.5f), y1 = (int)FLOORF(py + s + 0.5f);
    int sum = I[(y1 + 1) * stride + x1 + 1] - I[y0 * stride + x1 + 1] - I[(y1 + 1) * stride + x0] + I[y0 * stride + x0];
    out[p] = sum / ((x1 - x0 + 1) * (y1 - y0 + 1));
  }
}

/* ---- HoofrExtractor::describe: orientation (hoofr.md section 2.5: fixed-point weights, 64-bit
   sums, atan2 in double when the device has fp64) and the 256 tests on the rotated pattern.
   corners: (x, y, score, octave) per keypoint; writes the Keypoint (16 B) and Descriptor (32 B)
   records of the feature port layout (features.hpp) at feat + 16. */
KERNEL void hoofr_describe(CONST_G int* I, int stride, CONST_G float* corners, int n, CONST_G float* pattern,
                           CONST_G i64_t* orient_w, CONST_G uchar* orient_ab, CONST_G uchar* pair_ab, GLOBAL uchar* feat) {
  int i = GID0;
  if (i >= n) return;
  float x = corners[4 * i], y = corners[4 * i + 1], score = corners[4 * i + 2];
  int scale = (int)corners[4 * i + 3];
  int samp[49];
  hoofr_sample(I, stride, pattern + (scale * 256) * 49 * 3, x, y, samp);
  i64_t ox = 0, oy = 0;
  for (int m = 0; m < 40; ++m) {
    i64_t d = (i64_t)(samp[orient_ab[2 * m]] - samp[orient_ab[2 * m + 1]]);
    ox += d * orient_w[2 * m];
    oy += d * orient_w[2 * m + 1];
  }
  real_t deg = ATAN2R((real_t)oy, (real_t)ox) * (real_t)180.0 / (real_t)3.14159265358979311599796346854;
  int bin = (int)FLOORR((real_t)256.0 * deg / (real_t)360.0 + (real_t)0.5);
  bin = ((bin % 256) + 256) % 256;
  hoofr_sample(I, stride, pattern + (scale * 256 + bin) * 49 * 3, x, y, samp);
  uint words[8];
  for (int k = 0; k < 8; ++k) words[k] = 0u;
  for (int k = 0; k < 256; ++k)
    if (samp[pair_ab[2 * k]] >= samp[pair_ab[2 * k + 1]]) words[k >> 5] |= 1u << (k & 31);
  GLOBAL float* kp = (GLOBAL float*)(feat + 16 + 16 * i);
  kp[0] = x;
  kp[1] = y;
  kp[2] = score;
  GLOBAL uchar* kb = feat + 16 + 16 * i + 12;
  kb[0] = (uchar)scale;
  kb[1] = (uchar)bin;
  kb[2] = 0;
  kb[3] = 0;
  GLOBAL uchar* db = feat + 16 + 16 * n + 32 * i;
  for (int k = 0; k < 32; ++k) db[k] = (uchar)((words[k >> 2] >> (8 * (k & 3))) & 255u);
}

DEVICE_FN int hoofr_hamming(CONST_G uint* a, CONST_G uint* b) {
  int d = 0;
  for (int k = 0; k < 8; ++k) d += POPCOUNT(a[k] ^ b[k]);
  return d;
}

/* Best and second-best distance with the lowest index among equal bests: the result of the
   CPU's ascending scan with strict comparisons, whatever order the candidates come in. */
DEVICE_FN void hoofr_best2(int d, int t, int* best, int* second, int* bt) {
  if (d < *best) {
    *second = *best;
    *best = d;
    *bt = t;
  } else {
    if (d < *second) *second = d;
    if (d == *best && t < *bt) *bt = t;
  }
}

/* ---- match_bruteforce: descriptors are 8 words each; out = (train, distance, second). */
KERNEL void hoofr_match_bf(CONST_G uint* q, int q_off, int nq, CONST_G uint* t, int t_off, int nt, GLOBAL int* out) {
  int i = GID0;
  if (i >= nq) return;
  q += q_off;
  t += t_off;
  int best = 256, second = 256, bt = -1;
  for (int j = 0; j < nt; ++j) hoofr_best2(hoofr_hamming(q + 8 * i, t + 8 * j), j, &best, &second, &bt);
  out[3 * i] = bt;
  out[3 * i + 1] = best;
  out[3 * i + 2] = second;
}

/* ---- match_grid's search (FeatureGrid::around: the 3x3 cells around each expected position);
   cells as CSR (cell_start[cols*rows+1], cell_idx). The one-query-per-train rule runs on the host. */
KERNEL void hoofr_match_grid(CONST_G uint* q, int q_off, int nq, CONST_G float* pos, CONST_G uint* t, int t_off,
                             CONST_G int* cell_start, CONST_G int* cell_idx, int cell, int cols, int rows, GLOBAL int* out) {
  int i = GID0;
  if (i >= nq) return;
  q += q_off;
  t += t_off;
  int best = 256, second = 256, bt = -1;
  float x = pos[2 * i], y = pos[2 * i + 1];
  if (x >= 0.0f && y >= 0.0f) {
    int cx = (int)x / cell, cy = (int)y / cell;
    if (cx < cols + 1 && cy < rows + 1) {
      int y0 = cy - 1 < 0 ? 0 : cy - 1, y1 = cy + 1 > rows - 1 ? rows - 1 : cy + 1;
      int x0 = cx - 1 < 0 ? 0 : cx - 1, x1 = cx + 1 > cols - 1 ? cols - 1 : cx + 1;
      for (int yy = y0; yy <= y1; ++yy)
        for (int xx = x0; xx <= x1; ++xx) {
          int c = yy * cols + xx;
          for (int k = cell_start[c]; k < cell_start[c + 1]; ++k) {
            int j = cell_idx[k];
            hoofr_best2(hoofr_hamming(q + 8 * i, t + 8 * j), j, &best, &second, &bt);
          }
        }
    }
  }
  out[3 * i] = bt;
  out[3 * i + 1] = best;
  out[3 * i + 2] = second;
}

/* ---- match_stereo (hoofr.md section 3.5 step 1): per left keypoint the right keypoint of
   minimum Hamming distance (lowest index on ties) within the row band, octave +-1 and the
   disparity range, then the SAD + parabola sub-pixel refinement. Keypoints and descriptors are
   read in the feature port layout (16-byte header, 16-byte keypoints, 32-byte descriptors).
   Thresholds are pre-rounded on the host so that float comparisons equal the CPU's double ones:
   band[o] and fmax = the largest floats <= the CPU's bounds, fmin = the smallest float >= its
   minimum; rp = (min_disparity, max_disparity) in real_t for the refined disparity. */
KERNEL void hoofr_stereo(CONST_G uchar* lf, int nl, CONST_G uchar* rf, int nr, CONST_G float* band, float fmin, float fmax,
                         CONST_G real_t* rp, CONST_G uchar* limg, int loff, CONST_G uchar* rimg, int roff, int w, int h,
                         int subpixel, int patch, int search, int max_distance, GLOBAL int* out, GLOBAL float* disp_out) {
  int i = GID0;
  if (i >= nl) return;
  CONST_G float* kl = (CONST_G float*)(lf + 16 + 16 * i);
  int lo = (int)lf[16 + 16 * i + 12];
  float lx = kl[0], ly = kl[1];
  float b = band[lo];
  CONST_G uint* dl = (CONST_G uint*)(lf + 16 + 16 * nl + 32 * i);
  int best = 256, bj = -1;
  float bd = 0.0f;
  for (int j = 0; j < nr; ++j) {
    CONST_G float* kr = (CONST_G float*)(rf + 16 + 16 * j);
    int ro = (int)rf[16 + 16 * j + 12];
    if (FABSF(kr[1] - ly) > b || ro - lo > 1 || lo - ro > 1) continue;
    float d = lx - kr[0];
    if (d < fmin || d > fmax) continue;
    int dist = hoofr_hamming(dl, (CONST_G uint*)(rf + 16 + 16 * nr + 32 * j));
    if (dist < best) {
      best = dist;
      bj = j;
      bd = d;
    }
  }
  if (bj >= 0 && best <= max_distance && subpixel) {
    int hp = patch, s = search;
    int xl = (int)ROUNDF(lx), y = (int)ROUNDF(ly);
    CONST_G float* kr = (CONST_G float*)(rf + 16 + 16 * bj);
    int xr0 = (int)ROUNDF(kr[0]);
    if (y - hp >= 0 && y + hp < h && xl - hp >= 0 && xl + hp < w && xr0 - s - 1 - hp >= 0 && xr0 + s + 1 + hp < w) {
      i64_t cost[64];
      for (int k = -s - 1; k <= s + 1; ++k) {
        i64_t acc = 0;
        for (int v = -hp; v <= hp; ++v) {
          CONST_G uchar* a = limg + loff + (y + v) * w + xl;
          CONST_G uchar* c = rimg + roff + (y + v) * w + xr0 + k;
          for (int u = -hp; u <= hp; ++u) {
            int diff = (int)a[u] - (int)c[u];
            acc += diff < 0 ? -diff : diff;
          }
        }
        cost[k + s + 1] = acc;
      }
      int bi = 1;
      i64_t bc = cost[1];
      for (int k = 1; k <= 2 * s + 1; ++k)
        if (cost[k] < bc) {
          bc = cost[k];
          bi = k;
        }
      real_t c0 = (real_t)cost[bi - 1], c1 = (real_t)cost[bi], c2 = (real_t)cost[bi + 1];
      real_t den = (real_t)2.0 * (c0 + c2 - (real_t)2.0 * c1);
      real_t delta = den > (real_t)0.0 ? (c0 - c2) / den : (real_t)0.0;
      if ((delta < (real_t)0.0 ? -delta : delta) <= (real_t)1.0) {
        real_t xr = (real_t)(xr0 + (bi - s - 1)) + delta;
        real_t dd = (real_t)xl - xr;
        if (dd >= rp[0] && dd <= rp[1]) bd = (float)dd;
      }
    }
  }
  out[2 * i] = bj;
  out[2 * i + 1] = best;
  disp_out[i] = bd;
}

/* ---- Vocabulary::word: greedy descent of the k-majority tree (ties to the lower child). Nodes
   are 11 words: centre (8), first_child, children, word. */
KERNEL void hoofr_voc_words(CONST_G uint* d, int d_off, int n, CONST_G uint* nodes, GLOBAL int* out) {
  int i = GID0;
  if (i >= n) return;
  d += d_off;
  uint node = 0;
  while (nodes[11 * node + 9] != 0u) {
    uint first = nodes[11 * node + 8], children = nodes[11 * node + 9];
    uint best = first;
    int bd = 257;
    for (uint c = first; c < first + children; ++c) {
      int dist = hoofr_hamming(d + 8 * i, nodes + 11 * c);
      if (dist < bd) {
        bd = dist;
        best = c;
      }
    }
    node = best;
  }
  int word = (int)nodes[11 * node + 10];
  out[i] = word < 0 ? 0 : word;
}
)KERNELS"
