//! Shortest augmenting paths over a dense row-major matrix, one row at a time.
//!
//! The search is Dijkstra over columns with dense label arrays and no heap (the matrix is dense,
//! so every settled row costs one sweep anyway). Column duals `v` are kept; a matched row's dual is
//! recomputed from its matched edge (`u_i = c[i][col(i)] - v[col(i)]`), so matched edges are tight
//! by construction and there is no second dual array to drift out of step.
//!
//! Invariants between row augmentations (these make every intermediate matching a minimum-cost
//! matching of the rows it covers, so processing the rows one by one is exact):
//! - reduced costs `c[i][j] - u_i - v_j >= 0` for every matched row `i` and every column `j`;
//! - every column that still has room carries the same dual (they all start equal and a column is
//!   only ever settled, and its dual lowered, once it is full).
//!
//! A row that can reach no column with room (forbidden pairs, or capacity exhausted) is handled as
//! the insertion of one unit-capacity arc into an optimal flow: if swapping it in for an
//! already-matched row along an alternating path lowers the cost, the cheapest such swap is made,
//! else the row is left out. The set of matched rows never shrinks, so the result is a maximum
//! matching, and among those of minimum cost.

use super::kernels;

/// "No row" / "no column".
pub(crate) const NONE: usize = usize::MAX;

/// The column side of the matching: who sits where, and who has room.
pub(crate) trait Columns {
    /// Whether column `j` can take one more row.
    fn has_room(&self, j: usize) -> bool;
    /// Appends the rows assigned to column `j` to `out`.
    fn rows_of(&self, j: usize, out: &mut Vec<usize>);
    /// Moves `row` from column `from` (`NONE` if it had none) to column `to`.
    fn place(&mut self, row: usize, from: usize, to: usize);
    /// Removes `row` from column `col`.
    fn remove(&mut self, row: usize, col: usize);
    /// The lowest-index column with room whose label `d[j]` equals `mu`, when that is cheap to
    /// find (`NONE` otherwise). Ending a search there instead of settling a full column tied at
    /// the same label saves a row sweep per tie, which integer costs have many of.
    fn room_at(&mut self, _d: &[f64], _mu: f64) -> usize {
        NONE
    }
}

/// Every column takes at most one row.
#[derive(Debug, Default, Clone)]
pub(crate) struct UnitColumns {
    pub(crate) row4col: Vec<usize>,
    /// Columns that were free when last checked: a superset of the free columns, pruned when
    /// scanned. Valid after [`UnitColumns::rebuild_free`].
    free: Vec<usize>,
    /// Exact number of free columns.
    nfree: usize,
}

impl UnitColumns {
    pub(crate) fn reset(&mut self, cols: usize) {
        self.row4col.clear();
        self.row4col.resize(cols, NONE);
        self.rebuild_free();
    }

    /// Recomputes the free-column list after `row4col` was edited directly.
    pub(crate) fn rebuild_free(&mut self) {
        self.free.clear();
        let row4col = &self.row4col;
        self.free
            .extend((0..row4col.len()).filter(|&j| row4col[j] == NONE));
        self.nfree = self.free.len();
    }
}

impl Columns for UnitColumns {
    #[inline]
    fn has_room(&self, j: usize) -> bool {
        self.row4col[j] == NONE
    }
    #[inline]
    fn rows_of(&self, j: usize, out: &mut Vec<usize>) {
        out.push(self.row4col[j]);
    }
    #[inline]
    fn place(&mut self, row: usize, _from: usize, to: usize) {
        // `from` gets its new row in the next step of the path walk (or is the row's own old
        // column when the walk ends), so it needs no update here.
        if self.row4col[to] == NONE {
            self.nfree -= 1;
        }
        self.row4col[to] = row;
    }
    #[inline]
    fn remove(&mut self, _row: usize, col: usize) {
        if self.row4col[col] != NONE {
            self.nfree += 1;
            self.free.push(col);
        }
        self.row4col[col] = NONE;
    }
    fn room_at(&mut self, d: &[f64], mu: f64) -> usize {
        // With many free columns searches are short and the list long: not worth a scan.
        if self.nfree == 0 || self.nfree.saturating_mul(8) > self.row4col.len() {
            return NONE;
        }
        if self.free.len() > 2 * self.nfree {
            let row4col = &self.row4col;
            self.free.retain(|&j| row4col[j] == NONE);
        }
        let mut best = NONE;
        for &j in &self.free {
            if d[j] == mu && j < best && self.row4col[j] == NONE {
                best = j;
            }
        }
        best
    }
}

/// Column `j` takes up to `cap[j]` rows; the rows are listed per column instead of copying the
/// column `cap[j]` times, so a search settles a full column once and all its rows with it.
#[derive(Debug, Default, Clone)]
pub(crate) struct CapColumns {
    pub(crate) cap: Vec<u32>,
    pub(crate) members: Vec<Vec<usize>>,
}

impl CapColumns {
    pub(crate) fn reset(&mut self, caps: &[u32]) {
        self.cap.clear();
        self.cap.extend_from_slice(caps);
        self.members.resize_with(caps.len(), Vec::new);
        self.members.truncate(caps.len());
        for m in &mut self.members {
            m.clear();
        }
    }
}

impl Columns for CapColumns {
    #[inline]
    fn has_room(&self, j: usize) -> bool {
        (self.members[j].len() as u64) < u64::from(self.cap[j])
    }
    fn rows_of(&self, j: usize, out: &mut Vec<usize>) {
        out.extend_from_slice(&self.members[j]);
    }
    fn place(&mut self, row: usize, from: usize, to: usize) {
        if from != NONE {
            self.remove(row, from);
        }
        self.members[to].push(row);
    }
    fn remove(&mut self, row: usize, col: usize) {
        let list = &mut self.members[col];
        if let Some(p) = list.iter().position(|&r| r == row) {
            list.remove(p);
        }
    }
}

/// What happened to the row handed to [`Engine::augment`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Outcome {
    /// The row was matched and the matching grew by one.
    Grew,
    /// The matching kept its size; this row is (now) unmatched: the new row itself, or a row it
    /// displaced because that was cheaper.
    LeftOut(usize),
}

/// Reusable state of the shortest-augmenting-path solver for an `n × m` matrix.
#[derive(Debug, Default, Clone)]
pub(crate) struct Engine {
    /// Column duals.
    pub(crate) v: Vec<f64>,
    /// Column of each row, `NONE` if unmatched.
    pub(crate) col4row: Vec<usize>,
    d: Vec<f64>,
    pred: Vec<usize>,
    vsave: Vec<f64>,
    /// Columns settled in the current search with their labels, in settling order.
    settled: Vec<(usize, f64)>,
    rowq: Vec<usize>,
    /// Rows settled in the current search with the cost change of dropping them.
    tree: Vec<(usize, f64)>,
}

impl Engine {
    /// Prepares for a cold start: no matches, all column duals zero.
    pub(crate) fn reset(&mut self, rows: usize, cols: usize) {
        self.v.clear();
        self.v.resize(cols, 0.0);
        self.col4row.clear();
        self.col4row.resize(rows, NONE);
        self.size_buffers(cols);
    }

    /// Sizes the per-column scratch buffers (contents are overwritten by every search).
    pub(crate) fn size_buffers(&mut self, cols: usize) {
        self.d.resize(cols, f64::INFINITY);
        self.pred.resize(cols, NONE);
        self.vsave.resize(cols, 0.0);
    }

    /// Adds row `i0` (currently unmatched) to the matching; see the module docs.
    pub(crate) fn augment<C: Columns>(
        &mut self,
        c: &[f64],
        m: usize,
        cols: &mut C,
        i0: usize,
    ) -> Outcome {
        let row0 = &c[i0 * m..(i0 + 1) * m];
        // Most rows of an easy matrix find their cheapest column free: take it without touching
        // the label arrays (the search would settle nothing and change no dual).
        let (mu0, j0) = kernels::min_reduced(row0, &self.v);
        if j0 != NONE && cols.has_room(j0) {
            cols.place(i0, NONE, j0);
            self.col4row[i0] = j0;
            return Outcome::Grew;
        }
        if mu0 == f64::INFINITY {
            return Outcome::LeftOut(i0);
        }

        kernels::init_labels(row0, &self.v, &mut self.d, &mut self.pred, i0);
        // The fast check above already found the first minimum of exactly these labels.
        let (mut mu, mut jmin) = (mu0, j0);
        self.settled.clear();
        self.tree.clear();
        let sink = loop {
            if mu == f64::INFINITY {
                break NONE;
            }
            // The first column at the minimum label: if it has room, or another column tied at
            // `mu` has, the search ends; else it is settled. (Where `room_at` does not look, a
            // tied column with room is found on a later round, still at `mu`.)
            let first = jmin;
            if cols.has_room(first) {
                break first;
            }
            let tied = cols.room_at(&self.d, mu);
            if tied != NONE {
                break tied;
            }
            let j = first;
            self.settled.push((j, mu));
            self.vsave[j] = self.v[j];
            self.d[j] = f64::INFINITY;
            self.v[j] = f64::NEG_INFINITY;
            self.rowq.clear();
            cols.rows_of(j, &mut self.rowq);
            let mut next = (f64::INFINITY, NONE);
            for q in 0..self.rowq.len() {
                let r = self.rowq[q];
                let row = &c[r * m..(r + 1) * m];
                let ur = row[j] - self.vsave[j];
                let h = mu - ur;
                self.tree.push((r, h));
                next = kernels::relax(row, &self.v, &mut self.d, &mut self.pred, h, r);
            }
            if self.rowq.is_empty() {
                // A column of capacity zero: nothing behind it; find the next minimum.
                next = kernels::argmin(&self.d);
            }
            (mu, jmin) = next;
        };

        if sink != NONE {
            self.restore_duals(mu);
            self.walk_back(sink, i0, cols);
            return Outcome::Grew;
        }

        // Exhausted: every reachable column is full. Swap in i0 for the matched row whose removal
        // saves the most, if any saves anything (first in settling order on ties).
        let mut best: Option<(usize, f64)> = None;
        for &(r, h) in &self.tree {
            if h < 0.0 && best.is_none_or(|(_, bh)| h < bh) {
                best = Some((r, h));
            }
        }
        let Some((r, _)) = best else {
            // Nothing changes, so the duals before the search are still valid.
            for &(j, _) in &self.settled {
                self.v[j] = self.vsave[j];
            }
            return Outcome::LeftOut(i0);
        };
        let top = self
            .settled
            .iter()
            .map(|s| s.1)
            .fold(f64::NEG_INFINITY, f64::max);
        self.restore_duals(top);
        let jr = self.col4row[r];
        cols.remove(r, jr);
        self.col4row[r] = NONE;
        self.walk_back(jr, i0, cols);
        Outcome::LeftOut(r)
    }

    /// Restores the settled columns' duals, lowered by how far below `top` they settled.
    fn restore_duals(&mut self, top: f64) {
        for &(j, dj) in &self.settled {
            self.v[j] = self.vsave[j] - (top - dj);
        }
    }

    /// Flips the alternating path that ends at column `j` back to the new row `i0`.
    fn walk_back<C: Columns>(&mut self, mut j: usize, i0: usize, cols: &mut C) {
        loop {
            let i = self.pred[j];
            let prev = self.col4row[i];
            cols.place(i, prev, j);
            self.col4row[i] = j;
            if i == i0 {
                break;
            }
            j = prev;
        }
    }
}
