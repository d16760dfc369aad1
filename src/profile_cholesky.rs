//! Cholesky factorization in a variable band (profile, or envelope) for small systems.
//!
//! On the small meshes of co-simulation models the sparse supernodal factorization spends most
//! of its time in per-supernode overhead: a 4x4 plate (120 unknowns) took about 45 us for some
//! 8 * 10^4 multiply-adds. Ordered by reverse Cuthill-McKee, a shell's unknowns lie in a narrow
//! band (about 50 values per column of the factor for a mesh six elements across), and a factor that keeps
//! each column from the diagonal down to the last row whose band reaches it holds all of its
//! fill. The columns are stored one after the other, and the factorization is right-looking:
//! each finished column updates the columns its entries reach by contiguous multiply-adds, with
//! no symbolic overhead per update.
//!
//! With `first[i]` the first column of row `i`'s entries (new order), column `j` holds the rows
//! `j..=last[j]`, `last[j] = max { i : first[i] <= j }`; the fill of `L L^T = P A P^T` stays in
//! there, and `last` does not decrease, so a column's update reaches only rows the updated
//! columns hold.

use crate::math::madd;
use crate::memory::{try_vec, try_with_capacity, AllocError};

/// The profile factorization of matrices on one pattern: the ordering, the profile and its
/// values, and where each matrix entry of the lower triangle goes.
#[derive(Debug)]
pub struct ProfileCholesky {
    /// `perm[new] = old`.
    perm: Vec<usize>,
    /// Each column's last row (new numbering) and where it starts in `l`; `start[n]` is the
    /// size of the profile.
    last: Vec<usize>,
    start: Vec<usize>,
    /// The factor's columns, one after the other (the diagonal entry first in each).
    l: Vec<f64>,
    /// Each lower-triangle matrix entry: its index in the matrix's values and its place in `l`.
    from: Vec<(usize, usize)>,
    /// The permuted right-hand side of a solve.
    y: Vec<f64>,
}

impl ProfileCholesky {
    /// The ordering and profile of the `n` x `n` pattern (CSC, both triangles; an entry stored on
    /// one side only is kept too, and read where it falls in the lower triangle of the new order).
    pub fn new(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<Self, AllocError> {
        let perm = reverse_cuthill_mckee(n, col_ptr, row_idx)?;
        let mut inverse = try_vec(n, 0, "profile ordering")?;
        for (new, &old) in perm.iter().enumerate() {
            inverse[old] = new;
        }
        // the first column of each row (new numbering), over the entries of both triangles, so
        // that a pattern that is not structurally symmetric keeps every lower entry inside;
        // then each column's last row, as the running maximum over the rows
        let mut first: Vec<usize> = try_vec(n, 0, "profile")?;
        for (i, f) in first.iter_mut().enumerate() {
            *f = i;
        }
        for (old_col, rows) in col_ptr.windows(2).enumerate() {
            for &old_row in &row_idx[rows[0]..rows[1]] {
                let (a, b) = (inverse[old_row], inverse[old_col]);
                let (i, j) = (a.max(b), a.min(b));
                first[i] = first[i].min(j);
            }
        }
        let mut last: Vec<usize> = try_vec(n, 0, "profile")?;
        for (i, &f) in first.iter().enumerate() {
            last[f] = last[f].max(i);
        }
        // (first[j] <= j, so last[j] >= j already)
        for j in 1..n {
            last[j] = last[j].max(last[j - 1]);
        }
        let mut start = try_vec(n + 1, 0, "profile")?;
        for j in 0..n {
            start[j + 1] = start[j] + (last[j] - j + 1);
        }
        let mut from = try_with_capacity(row_idx.len() / 2 + n, "profile map")?;
        for (j, &old) in perm.iter().enumerate() {
            for k in col_ptr[old]..col_ptr[old + 1] {
                let i = inverse[row_idx[k]];
                if i >= j {
                    from.push((k, start[j] + i - j));
                }
            }
        }
        Ok(ProfileCholesky {
            l: try_vec(start[n], 0.0, "profile factor")?,
            y: try_vec(n, 0.0, "profile solve")?,
            perm,
            last,
            start,
            from,
        })
    }

    /// The number of values the factor holds.
    pub fn len_values(&self) -> usize {
        self.l.len()
    }

    /// The bytes of the ordering, the profile and the map of the matrix's entries.
    pub fn index_bytes(&self) -> u64 {
        (8 * (self.perm.len() + self.last.len() + self.start.len() + self.y.len()) + 16 * self.from.len()) as u64
    }

    /// Factorizes the symmetric matrix with values `vals` on the pattern (only the lower
    /// triangle is read); false when it is not positive definite (a pivot that is not
    /// positive and finite).
    pub fn factorize(&mut self, vals: &[f64]) -> bool {
        self.l.fill(0.0);
        for &(k, p) in &self.from {
            self.l[p] = vals[k];
        }
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { factor_columns_fma(&mut self.l, &self.last, &self.start) };
        }
        factor_columns::<false>(&mut self.l, &self.last, &self.start)
    }

    /// Solves `A x = rhs` in place with the last successful factorization.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        let y = &mut self.y;
        for (yi, &old) in y.iter_mut().zip(&self.perm) {
            *yi = rhs[old];
        }
        #[cfg(target_arch = "x86_64")]
        let fma = has_fma();
        #[cfg(not(target_arch = "x86_64"))]
        let fma = false;
        if fma {
            // SAFETY: the CPU supports the features the function is compiled for (checked above).
            #[cfg(target_arch = "x86_64")]
            unsafe {
                substitute_fma(&self.l, &self.last, &self.start, y)
            };
        } else {
            substitute::<false>(&self.l, &self.last, &self.start, y);
        }
        for (yi, &old) in y.iter().zip(&self.perm) {
            rhs[old] = *yi;
        }
    }
}

/// Whether the CPU runs the AVX2 + FMA copies.
#[cfg(target_arch = "x86_64")]
fn has_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn factor_columns_fma(l: &mut [f64], last: &[usize], start: &[usize]) -> bool {
    factor_columns::<true>(l, last, start)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn substitute_fma(l: &[f64], last: &[usize], start: &[usize], y: &mut [f64]) {
    substitute::<true>(l, last, start, y)
}

/// The factorization in place, column after column, each finished column updating the ones
/// its rows reach (`F`: fused multiply-adds).
#[inline(always)]
fn factor_columns<const F: bool>(l: &mut [f64], last: &[usize], start: &[usize]) -> bool {
    for k in 0..last.len() {
        let (col, rest) = l[start[k]..].split_at_mut(start[k + 1] - start[k]);
        let d = col[0];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        col[0] = d;
        let below = &mut col[1..];
        let inv = 1.0 / d;
        for v in below.iter_mut() {
            *v *= inv;
        }
        // column j = k + 1 + a takes -L_jk times the rows j..=last[k] of column k
        for a in 0..below.len() {
            let j = k + 1 + a;
            let ljk = below[a];
            if ljk == 0.0 {
                continue;
            }
            let cj = &mut rest[start[j] - start[k + 1]..];
            for (t, &s) in cj[..below.len() - a].iter_mut().zip(&below[a..]) {
                *t = madd::<F>(-ljk, s, *t);
            }
        }
    }
    true
}

/// `y = L^-T L^-1 y` (forward by columns, backward by dot products of the columns).
#[inline(always)]
fn substitute<const F: bool>(l: &[f64], last: &[usize], start: &[usize], y: &mut [f64]) {
    let n = last.len();
    for k in 0..n {
        let col = &l[start[k]..start[k + 1]];
        let yk = y[k] / col[0];
        y[k] = yk;
        for (t, &s) in y[k + 1..=last[k]].iter_mut().zip(&col[1..]) {
            *t = madd::<F>(-s, yk, *t);
        }
    }
    for k in (0..n).rev() {
        let col = &l[start[k]..start[k + 1]];
        let s = dot::<F>(&col[1..], &y[k + 1..=last[k]]);
        y[k] = (y[k] - s) / col[0];
    }
}

/// `a . b` in eight independent lanes (two vectors of four), so that it runs in vectors.
#[inline(always)]
fn dot<const F: bool>(a: &[f64], b: &[f64]) -> f64 {
    let (ac, ar) = a.as_chunks::<8>();
    let (bc, br) = b.as_chunks::<8>();
    let mut acc = [0.0; 8];
    for (x, y) in ac.iter().zip(bc) {
        for m in 0..8 {
            acc[m] = madd::<F>(x[m], y[m], acc[m]);
        }
    }
    let mut s = ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]));
    for (x, y) in ar.iter().zip(br) {
        s = madd::<F>(*x, *y, s);
    }
    s
}

/// The reverse Cuthill-McKee ordering of the pattern's graph (`perm[new] = old`): each
/// connected part from a pseudo-peripheral vertex in breadth-first order, neighbours by
/// increasing degree, and the whole order reversed. It keeps the profile small.
pub fn reverse_cuthill_mckee(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Result<Vec<usize>, AllocError> {
    let degree = |v: usize| col_ptr[v + 1] - col_ptr[v];
    let mut order = try_with_capacity(n, "ordering")?;
    let mut visited = try_vec(n, false, "ordering")?;
    let mut level = try_vec(n, usize::MAX, "ordering")?;
    let mut queue = try_with_capacity(n, "ordering")?;
    let mut neighbours = Vec::new();
    for seed in 0..n {
        if visited[seed] {
            continue;
        }
        let root = peripheral(seed, (col_ptr, row_idx), (&visited, &mut level), &mut queue);
        let begin = order.len();
        visited[root] = true;
        order.push(root);
        let mut head = begin;
        while head < order.len() {
            let v = order[head];
            head += 1;
            neighbours.clear();
            neighbours.extend(row_idx[col_ptr[v]..col_ptr[v + 1]].iter().copied().filter(|&w| !visited[w]));
            neighbours.sort_unstable_by_key(|&w| (degree(w), w));
            for &w in &neighbours {
                visited[w] = true;
                order.push(w);
            }
        }
    }
    order.reverse();
    debug_assert_eq!(order.len(), n, "every vertex ordered once");
    Ok(order)
}

/// A pseudo-peripheral vertex of the part holding `seed` (George and Liu): repeated
/// breadth-first searches from a vertex of least degree in the last level, while the depth
/// grows. The searches stay among the vertices not yet `visited` (a pattern that is not
/// structurally symmetric may lead from one part into another that is already ordered).
fn peripheral(
    seed: usize,
    (col_ptr, row_idx): (&[usize], &[usize]),
    (visited, level): (&[bool], &mut [usize]),
    queue: &mut Vec<usize>,
) -> usize {
    let degree = |v: usize| col_ptr[v + 1] - col_ptr[v];
    let mut root = seed;
    let mut depth = 0;
    loop {
        // breadth-first levels from root (`level` reset for the vertices reached)
        queue.clear();
        queue.push(root);
        level[root] = 0;
        let mut head = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            for &w in &row_idx[col_ptr[v]..col_ptr[v + 1]] {
                if level[w] == usize::MAX && !visited[w] {
                    level[w] = level[v] + 1;
                    queue.push(w);
                }
            }
        }
        let last = level[*queue.last().expect("the root is reached")];
        let candidate = queue.iter().copied().filter(|&v| level[v] == last).min_by_key(|&v| (degree(v), v));
        for &v in queue.iter() {
            level[v] = usize::MAX;
        }
        match candidate {
            Some(c) if last > depth => {
                depth = last;
                root = c;
            }
            _ => return root,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric positive definite matrix on the pattern of a `k` x `k` grid of blocks of
    /// `b` unknowns (neighbours in the 3x3 stencil coupled), numbered column by column in a
    /// scrambled order, in CSC with both triangles.
    fn grid(k: usize, b: usize) -> (usize, Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = k * k * b;
        let scramble = |v: usize| (v * 7919) % n;
        let mut cols = vec![Vec::new(); n];
        for (gx, gy) in (0..k).flat_map(|x| (0..k).map(move |y| (x, y))) {
            for (hx, hy) in (0..k).flat_map(|x| (0..k).map(move |y| (x, y))) {
                if gx.abs_diff(hx) > 1 || gy.abs_diff(hy) > 1 {
                    continue;
                }
                for a in 0..b {
                    for c in 0..b {
                        let (i, j) = ((gx * k + gy) * b + a, (hx * k + hy) * b + c);
                        let v = if i == j {
                            40.0
                        } else {
                            1.0 / (1.0 + (i + 2 * j) as f64 % 5.0 + (j + 2 * i) as f64 % 5.0)
                        };
                        cols[scramble(j)].push((scramble(i), v));
                    }
                }
            }
        }
        let (mut cp, mut ri, mut vals) = (vec![0], Vec::new(), Vec::new());
        for mut c in cols {
            c.sort_by_key(|e| e.0);
            for (r, v) in c {
                ri.push(r);
                vals.push(v);
            }
            cp.push(ri.len());
        }
        (n, cp, ri, vals)
    }

    fn multiply(cp: &[usize], ri: &[usize], vals: &[f64], x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        for j in 0..x.len() {
            for k in cp[j]..cp[j + 1] {
                y[ri[k]] += vals[k] * x[j];
            }
        }
        y
    }

    #[test]
    fn solves_a_grid_system_to_rounding() {
        let (n, cp, ri, vals) = grid(6, 6);
        let mut p = ProfileCholesky::new(n, &cp, &ri).unwrap();
        assert!(p.factorize(&vals));
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = multiply(&cp, &ri, &vals, &x);
        p.solve(&mut b);
        let err = b.iter().zip(&x).map(|(a, c)| (a - c).abs()).fold(0.0f64, f64::max);
        assert!(err < 1e-12, "solution error {err:e}");
    }

    #[test]
    fn the_ordering_narrows_the_profile() {
        // scrambled, the profile is close to the full lower triangle; ordered, about n times
        // the band of some two block rows of the grid
        let (n, cp, ri, _) = grid(8, 6);
        let p = ProfileCholesky::new(n, &cp, &ri).unwrap();
        assert!(p.len_values() < n * 20 * 6, "{} values for {n} unknowns", p.len_values());
        let perm = &p.perm;
        let mut seen = vec![false; n];
        assert!(perm.len() == n && perm.iter().all(|&o| !std::mem::replace(&mut seen[o], true)));
    }

    #[test]
    fn refuses_an_indefinite_matrix() {
        let (n, cp, ri, mut vals) = grid(3, 2);
        let mut p = ProfileCholesky::new(n, &cp, &ri).unwrap();
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                if ri[k] == j && j == n / 2 {
                    vals[k] = -40.0;
                }
            }
        }
        assert!(!p.factorize(&vals));
    }

    /// A pattern that holds an entry on one side of the diagonal only (an explicit zero whose
    /// mirror is not stored), on either side: the entry stays inside the profile wherever the
    /// ordering puts it, and the symmetric values solve.
    #[test]
    fn keeps_entries_of_a_pattern_that_is_not_symmetric() {
        // a 5x5 matrix coupling 0-1 and 3-4, plus a stored zero at (4, 0) or at (0, 4) alone
        for one_sided in [(4, 0), (0, 4)] {
            let mut cols: Vec<Vec<(usize, f64)>> = (0..5).map(|j| vec![(j, 4.0 + j as f64)]).collect();
            for (a, b) in [(0, 1), (1, 0), (3, 4), (4, 3)] {
                cols[b].push((a, 1.0));
            }
            cols[one_sided.1].push((one_sided.0, 0.0));
            let (mut cp, mut ri, mut vals) = (vec![0], Vec::new(), Vec::new());
            for mut c in cols {
                c.sort_by_key(|e| e.0);
                ri.extend(c.iter().map(|e| e.0));
                vals.extend(c.iter().map(|e| e.1));
                cp.push(ri.len());
            }
            let mut p = ProfileCholesky::new(5, &cp, &ri).unwrap();
            assert!(p.factorize(&vals));
            let x = [1.0, 2.0, -1.0, 0.5, 3.0];
            let mut b = multiply(&cp, &ri, &vals, &x);
            p.solve(&mut b);
            assert!(b.iter().zip(&x).all(|(a, c)| (a - c).abs() < 1e-14), "{one_sided:?}: {b:?}");
        }
    }

    /// On a grid's pattern with a third of its off-diagonal entries stored on one side only,
    /// the ordering is a permutation and every stored entry that falls in the lower triangle
    /// lies inside its column's part of the profile.
    #[test]
    fn the_profile_holds_every_entry_of_a_pattern_that_is_not_symmetric() {
        let (n, cp, ri, _) = grid(5, 2);
        let (mut cp2, mut ri2) = (vec![0], Vec::new());
        for j in 0..n {
            ri2.extend(ri[cp[j]..cp[j + 1]].iter().copied().filter(|&i| !(i < j && (i + 2 * j) % 3 == 0)));
            cp2.push(ri2.len());
        }
        assert!(ri2.len() < ri.len());
        let p = ProfileCholesky::new(n, &cp2, &ri2).unwrap();
        let mut inverse = vec![usize::MAX; n];
        for (new, &old) in p.perm.iter().enumerate() {
            assert_eq!(std::mem::replace(&mut inverse[old], new), usize::MAX, "{old} ordered twice");
        }
        assert!(inverse.iter().all(|&v| v < n), "every unknown ordered");
        for j in 0..n {
            for &r in &ri2[cp2[j]..cp2[j + 1]] {
                let (a, b) = (inverse[r], inverse[j]);
                if a >= b {
                    assert!(a <= p.last[b], "entry ({a}, {b}) outside column {b} (last row {})", p.last[b]);
                }
            }
        }
    }

    #[test]
    fn orders_parts_that_are_not_connected() {
        // two uncoupled diagonal blocks and an isolated unknown
        let cp = vec![0, 2, 4, 6, 8, 9];
        let ri = vec![0, 1, 0, 1, 2, 3, 2, 3, 4];
        let vals = vec![4.0, 1.0, 1.0, 3.0, 5.0, 2.0, 2.0, 6.0, 7.0];
        let mut p = ProfileCholesky::new(5, &cp, &ri).unwrap();
        assert!(p.factorize(&vals));
        let x = [1.0, -2.0, 0.5, 3.0, -1.0];
        let mut b = multiply(&cp, &ri, &vals, &x);
        p.solve(&mut b);
        assert!(b.iter().zip(&x).all(|(a, c)| (a - c).abs() < 1e-14), "{b:?}");
    }
}
