//! Cholesky factorization in a variable band (profile, or envelope) for small systems.
//!
//! On the small meshes of co-simulation models the sparse supernodal factorization spends most
//! of its time in per-supernode overhead: a 4x4 plate (120 unknowns) took about 45 us for some
//! 8 * 10^4 multiply-adds. Ordered by reverse Cuthill-McKee, a shell's unknowns lie in a narrow
//! band (about 50 values per column of the factor for a mesh six elements across), and a factor
//! that keeps each column from the diagonal down to the last row whose band reaches it holds all
//! of its fill.
//!
//! With `first[i]` the first column of row `i`'s entries (new order), column `j` needs the rows
//! `j..=last[j]`, `last[j] = max { i : first[i] <= j }`; the fill of `L L^T = P A P^T` stays in
//! there, and `last` does not decrease. The columns are taken four at a time: block column `K`
//! (columns `4K..4K + 4`) holds the rows `4K..=last_K`, `last_K` the largest `last` of its
//! columns, each row as the four values of one vector, so that the factor's storage is the
//! profile rounded out to blocks of four columns (the order is padded to a multiple of four with
//! unknowns of their own). The factorization is right-looking by block columns: the 4x4 diagonal
//! block is factored, the rows below are solved against it, and each later block column the rows
//! reach is updated by a rank-four product in registers: per row one vector loaded, four
//! multiply-adds and one vector stored, against four loads and four stores for the same work
//! column by column.

use crate::math::madd;
use crate::memory::{try_vec, try_with_capacity, AllocError};

/// One row of a block column: its values in the block's four columns.
type Row = [f64; 4];

/// The profile factorization of matrices on one pattern: the ordering, the profile and its
/// values, and where each matrix entry of the lower triangle goes.
#[derive(Debug)]
pub struct ProfileCholesky {
    /// `perm[new] = old`, for the `n` unknowns of the matrix.
    perm: Vec<usize>,
    /// Each block column's last row (new numbering, padded unknowns included) and where its rows
    /// start in `l`; `start[blocks]` is the number of rows stored.
    last: Vec<usize>,
    start: Vec<usize>,
    /// The factor's block columns, one after the other (the 4x4 diagonal block first in each:
    /// its entries above the diagonal are scratch, never read).
    l: Vec<Row>,
    /// Each lower-triangle matrix entry: its index in the matrix's values and its place in the
    /// values of `l` (`4 * row + column in the block`).
    from: Vec<(usize, usize)>,
    /// The places of the padding unknowns' diagonal entries, which take a unit pivot.
    pad: Vec<usize>,
    /// The permuted (and padded) right-hand side of a solve.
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
        // padded to whole blocks of four (a padding unknown's column is its diagonal only)
        let blocks = n.div_ceil(4);
        let mut last_col: Vec<usize> = try_vec(4 * blocks, 0, "profile")?;
        for (i, &f) in first.iter().enumerate() {
            last_col[f] = last_col[f].max(i);
        }
        // (first[j] <= j gives last_col[j] >= j for the matrix's columns; a padding column
        // reaches its own row only)
        for j in 1..4 * blocks {
            last_col[j] = last_col[j].max(last_col[j - 1]).max(j);
        }
        let mut last = try_vec(blocks, 0, "profile")?;
        let mut start = try_vec(blocks + 1, 0, "profile")?;
        for k in 0..blocks {
            // (last_col does not decrease: the block's last column reaches farthest)
            last[k] = last_col[4 * k + 3];
            start[k + 1] = start[k] + (last[k] - 4 * k + 1);
        }
        let place = |i: usize, j: usize| 4 * (start[j / 4] + i - 4 * (j / 4)) + j % 4;
        let mut from = try_with_capacity(row_idx.len() / 2 + n, "profile map")?;
        for (j, &old) in perm.iter().enumerate() {
            for k in col_ptr[old]..col_ptr[old + 1] {
                let i = inverse[row_idx[k]];
                if i >= j {
                    from.push((k, place(i, j)));
                }
            }
        }
        let mut pad = try_with_capacity(4 * blocks - n, "profile")?;
        pad.extend((n..4 * blocks).map(|j| place(j, j)));
        Ok(ProfileCholesky {
            l: try_vec(start[blocks], [0.0; 4], "profile factor")?,
            y: try_vec(4 * blocks, 0.0, "profile solve")?,
            perm,
            last,
            start,
            from,
            pad,
        })
    }

    /// The number of values the factor holds.
    pub fn len_values(&self) -> usize {
        4 * self.l.len()
    }

    /// The bytes of the ordering, the profile and the map of the matrix's entries.
    pub fn index_bytes(&self) -> u64 {
        let words = self.perm.len() + self.last.len() + self.start.len() + self.y.len() + self.pad.len();
        (8 * words + 16 * self.from.len()) as u64
    }

    /// Factorizes the symmetric matrix with values `vals` on the pattern (only the lower
    /// triangle is read); false when it is not positive definite (a pivot that is not
    /// positive and finite).
    pub fn factorize(&mut self, vals: &[f64]) -> bool {
        self.l.fill([0.0; 4]);
        let l = self.l.as_flattened_mut();
        for &(k, p) in &self.from {
            l[p] = vals[k];
        }
        for &p in &self.pad {
            l[p] = 1.0;
        }
        #[cfg(target_arch = "x86_64")]
        if has_fma() {
            // SAFETY: the CPU supports the features the function is compiled for.
            return unsafe { factor_blocks_fma(&mut self.l, &self.last, &self.start) };
        }
        factor_blocks::<false>(&mut self.l, &self.last, &self.start)
    }

    /// Solves `A x = rhs` in place with the last successful factorization.
    pub fn solve(&mut self, rhs: &mut [f64]) {
        let y = &mut self.y;
        for (yi, &old) in y.iter_mut().zip(&self.perm) {
            *yi = rhs[old];
        }
        // (the padding unknowns' right-hand side is zero, and so their solution)
        y[self.perm.len()..].fill(0.0);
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
unsafe fn factor_blocks_fma(l: &mut [Row], last: &[usize], start: &[usize]) -> bool {
    factor_blocks::<true>(l, last, start)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn substitute_fma(l: &[Row], last: &[usize], start: &[usize], y: &mut [f64]) {
    substitute::<true>(l, last, start, y)
}

/// The factorization in place, block column after block column, each finished block column
/// updating the later ones its rows reach (`F`: fused multiply-adds).
#[inline(always)]
fn factor_blocks<const F: bool>(l: &mut [Row], last: &[usize], start: &[usize]) -> bool {
    for k in 0..last.len() {
        let (head, rest) = l.split_at_mut(start[k + 1]);
        let panel = &mut head[start[k]..];
        let Some(inv) = factor_diagonal::<F>(panel) else {
            return false;
        };
        let (diagonal, below) = panel.split_at_mut(4);
        for row in below.iter_mut() {
            solve_row::<F>(row, diagonal, &inv);
        }
        // block column j takes -L_K(rows of j..) L_K(rows of j)^T: row r of its rows takes
        // sum_p L_K[r][p] b[p], with b[p][c] = -L_K[4j + c][p] (zero for a row 4j + c past
        // the block column's last)
        let base = 4 * k;
        for j in k + 1..last.len() {
            if 4 * j > last[k] {
                break;
            }
            let own = &panel[4 * j - base..=last[k] - base];
            let b: [Row; 4] = std::array::from_fn(|p| std::array::from_fn(|c| own.get(c).map_or(0.0, |r| -r[p])));
            let target = &mut rest[start[j] - start[k + 1]..];
            for (t, s) in target.iter_mut().zip(own) {
                let mut acc = *t;
                for p in 0..4 {
                    for c in 0..4 {
                        acc[c] = madd::<F>(s[p], b[p][c], acc[c]);
                    }
                }
                *t = acc;
            }
        }
    }
    true
}

/// The 4x4 diagonal block at the top of a block column factored in place (its lower triangle
/// read and written); the reciprocals of its pivots, or None when a pivot is not positive and
/// finite.
#[inline(always)]
fn factor_diagonal<const F: bool>(a: &mut [Row]) -> Option<Row> {
    let mut inv = [0.0; 4];
    for c in 0..4 {
        let mut d = a[c][c];
        for p in 0..c {
            d = madd::<F>(-a[c][p], a[c][p], d);
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        a[c][c] = d;
        inv[c] = 1.0 / d;
        for r in c + 1..4 {
            let mut v = a[r][c];
            for p in 0..c {
                v = madd::<F>(-a[r][p], a[c][p], v);
            }
            a[r][c] = v * inv[c];
        }
    }
    Some(inv)
}

/// A row below the diagonal block solved against it: `x L_KK^T = a`.
#[inline(always)]
fn solve_row<const F: bool>(x: &mut Row, diagonal: &[Row], inv: &Row) {
    for c in 0..4 {
        let mut v = x[c];
        for p in 0..c {
            v = madd::<F>(-x[p], diagonal[c][p], v);
        }
        x[c] = v * inv[c];
    }
}

/// `y = L^-T L^-1 y` (forward and backward by block columns).
#[inline(always)]
fn substitute<const F: bool>(l: &[Row], last: &[usize], start: &[usize], y: &mut [f64]) {
    let blocks = last.len();
    for k in 0..blocks {
        let panel = &l[start[k]..start[k + 1]];
        let (head, tail) = y[4 * k..=last[k]].split_at_mut(4);
        for c in 0..4 {
            let mut v = head[c];
            for p in 0..c {
                v = madd::<F>(-panel[c][p], head[p], v);
            }
            head[c] = v / panel[c][c];
        }
        for (t, row) in tail.iter_mut().zip(&panel[4..]) {
            let mut v = *t;
            for c in 0..4 {
                v = madd::<F>(-row[c], head[c], v);
            }
            *t = v;
        }
    }
    for k in (0..blocks).rev() {
        let panel = &l[start[k]..start[k + 1]];
        let (head, tail) = y[4 * k..=last[k]].split_at_mut(4);
        let mut acc: Row = [head[0], head[1], head[2], head[3]];
        for (&t, row) in tail.iter().zip(&panel[4..]) {
            for c in 0..4 {
                acc[c] = madd::<F>(-row[c], t, acc[c]);
            }
        }
        for c in (0..4).rev() {
            let mut v = acc[c];
            for p in c + 1..4 {
                v = madd::<F>(-panel[p][c], head[p], v);
            }
            head[c] = v / panel[c][c];
        }
    }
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
    /// lies inside its column's part of the profile (its block column's rows).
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
                    let last = p.last[b / 4];
                    assert!(a <= last, "entry ({a}, {b}) outside column {b} (last row of its block {last})");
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
