//! Small fixed-size vector helpers used by the element kernels (plain arrays: no allocation,
//! fast in unoptimised builds too).

pub type V3 = [f64; 3];
pub type M3 = [[f64; 3]; 3];

#[inline]
pub fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub fn cross(a: &V3, b: &V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
#[inline]
pub fn norm(a: &V3) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
pub fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub fn normalize(a: &V3) -> V3 {
    let n = norm(a);
    scale(a, 1.0 / n)
}

/// Determinant of a 3x3 matrix given by its columns `m[col][row]`.
pub fn det3_cols(m: &M3) -> f64 {
    dot(&m[0], &cross(&m[1], &m[2]))
}

/// Inverse of a 3x3 matrix given by columns; returns the inverse as rows-major `inv[row][col]`.
/// The rows of the inverse are the contravariant (dual) basis vectors of the columns.
pub fn inv3_cols(m: &M3) -> Option<M3> {
    let det = det3_cols(m);
    if !det.is_finite() || det.abs() < 1e-300 {
        return None;
    }
    let r0 = scale(&cross(&m[1], &m[2]), 1.0 / det);
    let r1 = scale(&cross(&m[2], &m[0]), 1.0 / det);
    let r2 = scale(&cross(&m[0], &m[1]), 1.0 / det);
    Some([r0, r1, r2])
}

/// Rotation matrix (row-major) from an axis (any length > 0) and an angle in radians.
pub fn rotation_axis_angle(axis: &V3, angle: f64) -> M3 {
    let n = norm(axis);
    if n == 0.0 || angle == 0.0 {
        return [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    }
    let k = scale(axis, 1.0 / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + k[0] * k[0] * t, k[0] * k[1] * t - k[2] * s, k[0] * k[2] * t + k[1] * s],
        [k[1] * k[0] * t + k[2] * s, c + k[1] * k[1] * t, k[1] * k[2] * t - k[0] * s],
        [k[2] * k[0] * t - k[1] * s, k[2] * k[1] * t + k[0] * s, c + k[2] * k[2] * t],
    ]
}

/// Row-major matrix times vector.
#[inline]
pub fn matvec(m: &M3, v: &V3) -> V3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

/// The lower Cholesky factor `l` of the small dense symmetric positive definite `a`
/// (`l l^T = a`, row-major); `None` if `a` is not positive definite.
pub fn cholesky_lower<const N: usize>(a: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut l = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    Some(l)
}

/// Solves `l x = b` in place for the lower triangular `l`.
pub fn forward_substitute<const N: usize>(l: &[[f64; N]; N], b: &mut [f64; N]) {
    for i in 0..N {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Solves `l^T x = b` in place for the lower triangular `l`.
pub fn back_substitute_transposed<const N: usize>(l: &[[f64; N]; N], b: &mut [f64; N]) {
    for i in (0..N).rev() {
        let mut s = b[i];
        for k in i + 1..N {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Solves the small dense symmetric positive definite system `a x = b` in place by Cholesky.
/// `a` is row-major n x n. Returns false if not SPD.
pub fn cholesky_solve<const N: usize>(a: &[[f64; N]; N], b: &mut [f64; N]) -> bool {
    let Some(l) = cholesky_lower(a) else {
        return false;
    };
    forward_substitute(&l, b);
    back_substitute_transposed(&l, b);
    true
}

/// `a * b + c`, fused (one rounding) in the copies compiled with FMA (`F = true`: the element
/// kernel's and the profile factorization's), two operations in the portable ones (where
/// `mul_add` would be a slow library call). Rust never contracts `a * b + c` itself.
#[inline(always)]
pub(crate) fn madd<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `[f(0), f(1), .., f(N - 1)]`, always inlined: `std::array::from_fn` in the element
/// kernel is at times left as a call by the inliner, and a call leaves the kernel's SIMD
/// features behind (the callee is compiled for the baseline CPU).
#[inline(always)]
pub(crate) fn array_of<T: Copy + Default, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut a = [T::default(); N];
    for (i, v) in a.iter_mut().enumerate() {
        *v = f(i);
    }
    a
}
