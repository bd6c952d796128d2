//! A textbook reference solver for the tests: the O(n²m) Hungarian method with potentials
//! (H. W. Kuhn, Naval Research Logistics Quarterly, 1955; J. Munkres, J. SIAM, 1957; in the
//! shortest-path form taught in competitive-programming references), written
//! independently of the solver under test and kept deliberately plain. Finite costs only.

/// Cost lookup in the orientation the method works in.
type Getter<'a> = Box<dyn Fn(usize, usize) -> f64 + 'a>;

/// Minimum total cost of assigning every row of the smaller side, for a row-major `r × c` matrix.
pub fn reference_total(r: usize, c: usize, a: &[f64]) -> f64 {
    if r == 0 || c == 0 {
        return 0.0;
    }
    // Work with n <= m: transpose if needed.
    let (n, m, get): (usize, usize, Getter) = if r <= c {
        (r, c, Box::new(move |i, j| a[i * c + j]))
    } else {
        (c, r, Box::new(move |i, j| a[j * c + i]))
    };
    // 1-based arrays as in the classic formulation; column 0 is the virtual start.
    let mut u = vec![0.0f64; n + 1];
    let mut v = vec![0.0f64; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = get(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut total = 0.0;
    // Sum in row order of the original matrix, as the solver does.
    let mut pairs: Vec<(usize, usize)> = (1..=m)
        .filter(|&j| p[j] != 0)
        .map(|j| {
            if r <= c {
                (p[j] - 1, j - 1)
            } else {
                (j - 1, p[j] - 1)
            }
        })
        .collect();
    pairs.sort_unstable();
    for (i, j) in pairs {
        total += a[i * c + j];
    }
    total
}
