//! The symbolic phase: the symmetric structure of a matrix (its entries' positions and its
//! graph), analysed once per structure and reused by every numeric factorization.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::bits::{BitMatrix, push_ones};
use crate::{KktError, MAX_DIMENSION};

/// The identity of the next analysis.
static NEXT_ANALYSIS: AtomicU64 = AtomicU64::new(1);

/// The structure of a symmetric `n x n` matrix given as a list of entries, each naming one
/// triangle position `(row, col)` in either orientation (duplicates are summed).
///
/// The elimination order is chosen during each numeric factorization (minimum degree among
/// the numerically acceptable pivots), since IPOPT's zero constraint block makes any order
/// fixed in advance meet unacceptable pivots.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// Unique to one analysis and its clones: an analysis never changes, so a plan recorded
    /// on one with this identity fits it without comparing structures.
    id: u64,
    n: usize,
    /// Each input entry as (higher, lower) index.
    entries: Vec<(u32, u32)>,
    /// Off-diagonal adjacency of the matrix graph.
    adjacency: BitMatrix,
    /// For node `v`, `incident[incident_start[v]..incident_start[v + 1]]`: the input entries
    /// in its row, so that one row's scale costs its entries, not the matrix's.
    incident_start: Vec<usize>,
    incident: Vec<usize>,
}

impl Analysis {
    /// Analyses the structure of `entries` (0-based `(row, col)` pairs).
    pub fn new(n: usize, entries: &[(usize, usize)]) -> Result<Self, KktError> {
        if n == 0 || n > MAX_DIMENSION {
            return Err(KktError::Dimension(n));
        }
        let mut adjacency = BitMatrix::new(n);
        let mut normalized = Vec::with_capacity(entries.len());
        for (entry, &(row, col)) in entries.iter().enumerate() {
            if row >= n || col >= n {
                return Err(KktError::IndexOutOfRange { entry, row, col, n });
            }
            let (hi, lo) = (row.max(col), row.min(col));
            if hi != lo {
                adjacency.set(hi, lo);
                adjacency.set(lo, hi);
            }
            // Both fit u32: n <= MAX_DIMENSION.
            normalized.push((hi as u32, lo as u32));
        }
        let (incident_start, incident) = incidence(n, &normalized);
        Ok(Self {
            id: NEXT_ANALYSIS.fetch_add(1, Ordering::Relaxed),
            n,
            entries: normalized,
            adjacency,
            incident_start,
            incident,
        })
    }

    /// Analyses a matrix in Pardiso's one-based compressed-row form (`ia` of length n + 1,
    /// `ja` of length `ia[n] - 1`).
    pub fn from_one_based_csr(n: usize, ia: &[i32], ja: &[i32]) -> Result<Self, KktError> {
        let invalid = |what: String| KktError::InvalidStructure(what);
        if ia.len() != n + 1 {
            return Err(invalid(format!("ia has {} entries for n = {n}", ia.len())));
        }
        if ia[0] != 1 {
            return Err(invalid(format!("ia[0] = {}, expected 1", ia[0])));
        }
        let nnz = ia[n]
            .checked_sub(1)
            .and_then(|v| usize::try_from(v).ok())
            .ok_or_else(|| invalid(format!("ia[n] = {}", ia[n])))?;
        if ja.len() != nnz {
            return Err(invalid(format!(
                "ja has {} entries, ia says {nnz}",
                ja.len()
            )));
        }
        let mut entries = Vec::with_capacity(nnz);
        for row in 0..n {
            let (start, end) = (ia[row], ia[row + 1]);
            if end < start {
                return Err(invalid(format!("ia decreases at row {row}")));
            }
            for k in start..end {
                let col = ja[(k - 1) as usize];
                let col = usize::try_from(col - 1).map_err(|_| KktError::IndexOutOfRange {
                    entry: (k - 1) as usize,
                    row,
                    col: 0,
                    n,
                })?;
                entries.push((row, col));
            }
        }
        Self::new(n, &entries)
    }

    /// The dimension n.
    pub fn dimension(&self) -> usize {
        self.n
    }

    /// Number of input entries (the length of every value array).
    pub fn entries(&self) -> usize {
        self.entries.len()
    }

    /// The minimum-degree elimination order of the structure alone (ties to the lower
    /// index), a permutation of `0..n`.
    pub fn minimum_degree_order(&self) -> Vec<usize> {
        minimum_degree(&self.adjacency, self.n)
    }

    /// The largest magnitude in each row of the matrix with `values` into `scales` (length
    /// n): the scale of the zero-pivot test, the same for dynamic and replayed pivots.
    pub(crate) fn row_scales(&self, values: &[f64], scales: &mut Vec<f64>) {
        scales.clear();
        scales.resize(self.n, 0.0);
        for (&(hi, lo), &v) in self.entries.iter().zip(values) {
            let (hi, lo) = (hi as usize, lo as usize);
            scales[hi] = scales[hi].max(v.abs());
            scales[lo] = scales[lo].max(v.abs());
        }
    }

    /// The largest magnitude in row `node` of the matrix with `values`: entry `node` of
    /// [`Self::row_scales`], for a test that needs the scale of few rows.
    pub(crate) fn row_scale(&self, node: usize, values: &[f64]) -> f64 {
        self.incident[self.incident_start[node]..self.incident_start[node + 1]]
            .iter()
            .fold(0.0_f64, |m, &k| m.max(values[k].abs()))
    }

    /// Its identity, shared only with its clones.
    pub(crate) fn id(&self) -> u64 {
        self.id
    }

    pub(crate) fn normalized_entries(&self) -> &[(u32, u32)] {
        &self.entries
    }

    pub(crate) fn adjacency(&self) -> &BitMatrix {
        &self.adjacency
    }

    /// Entries of the factor `L` (below the diagonal) if the structure's minimum-degree order
    /// could be followed without pivoting: a lower bound for what numerical pivoting allows.
    pub fn predicted_fill(&self) -> usize {
        let mut graph = self.adjacency.clone();
        let (mut neighbours, mut row) = (Vec::new(), Vec::new());
        let mut fill = 0;
        for p in self.minimum_degree_order() {
            neighbours.clear();
            push_ones(graph.row(p), &mut neighbours);
            fill += neighbours.len();
            eliminate(&mut graph, p, &neighbours, &mut row);
        }
        fill
    }
}

/// The entries (indexes into `entries`) in each node's row, grouped by node (counting sort):
/// the group starts and the concatenated groups.
fn incidence(n: usize, entries: &[(u32, u32)]) -> (Vec<usize>, Vec<usize>) {
    let mut start = vec![0; n + 1];
    for &(hi, lo) in entries {
        start[hi as usize + 1] += 1;
        if hi != lo {
            start[lo as usize + 1] += 1;
        }
    }
    for v in 0..n {
        start[v + 1] += start[v];
    }
    let mut incident = vec![0; start[n]];
    let mut fill = start.clone();
    for (k, &(hi, lo)) in entries.iter().enumerate() {
        let nodes = if hi == lo { &[hi][..] } else { &[hi, lo][..] };
        for &v in nodes {
            incident[fill[v as usize]] = k;
            fill[v as usize] += 1;
        }
    }
    (start, incident)
}

/// Removes `p` from the graph and makes its `neighbours` a clique (`row` is scratch space).
pub(crate) fn eliminate(graph: &mut BitMatrix, p: usize, neighbours: &[usize], row: &mut Vec<u64>) {
    row.clear();
    row.extend_from_slice(graph.row(p));
    for &i in neighbours {
        graph.or_row(i, row);
        graph.clear(i, i);
        graph.clear(i, p);
    }
}

/// The minimum-degree order on the explicit elimination graph; ties go to the lower index.
fn minimum_degree(adjacency: &BitMatrix, n: usize) -> Vec<usize> {
    let mut graph = adjacency.clone();
    let mut degree: Vec<usize> = (0..n).map(|i| graph.count_row(i)).collect();
    let mut alive = vec![true; n];
    let mut order = Vec::with_capacity(n);
    let (mut neighbours, mut row) = (Vec::new(), Vec::new());
    for _ in 0..n {
        let Some(p) = (0..n).filter(|&i| alive[i]).min_by_key(|&i| degree[i]) else {
            break;
        };
        alive[p] = false;
        order.push(p);
        neighbours.clear();
        push_ones(graph.row(p), &mut neighbours);
        eliminate(&mut graph, p, &neighbours, &mut row);
        for &i in &neighbours {
            degree[i] = graph.count_row(i);
        }
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An arrow matrix: node 0 coupled to all others. Eliminating the hub first fills the
    /// whole matrix; minimum degree eliminates it once one leaf is left (the two then tie at
    /// degree 1) and creates no fill.
    #[test]
    fn minimum_degree_eliminates_the_hub_of_an_arrow_last() {
        let n = 6;
        let mut entries: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        entries.extend((1..n).map(|i| (0, i)));
        let analysis = Analysis::new(n, &entries).unwrap();
        let order = analysis.minimum_degree_order();
        let hub = order.iter().position(|&p| p == 0).unwrap();
        assert_eq!(hub, n - 2);
        assert_eq!(analysis.predicted_fill(), n - 1);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n).collect::<Vec<_>>());
    }

    #[test]
    fn one_row_scale_equals_the_row_scales() {
        let entries = [(0, 0), (0, 2), (2, 0), (1, 1), (2, 1), (2, 2)];
        let values = [1.0, -4.0, 0.5, -2.0, 3.0, 0.25];
        let analysis = Analysis::new(3, &entries).unwrap();
        let mut scales = Vec::new();
        analysis.row_scales(&values, &mut scales);
        assert_eq!(scales, [4.0, 3.0, 4.0]);
        for (v, &scale) in scales.iter().enumerate() {
            assert_eq!(analysis.row_scale(v, &values), scale);
        }
    }

    #[test]
    fn one_based_csr_is_read_and_checked() {
        // Upper triangle of [[1, 2, 0], [2, 3, 4], [0, 4, 5]].
        let ia = [1, 3, 5, 6];
        let ja = [1, 2, 2, 3, 3];
        let analysis = Analysis::from_one_based_csr(3, &ia, &ja).unwrap();
        assert_eq!(analysis.entries(), 5);
        assert_eq!(analysis.dimension(), 3);
        assert!(matches!(
            Analysis::from_one_based_csr(3, &[1, 3, 5, 6], &[1, 2, 2, 4, 3]),
            Err(KktError::IndexOutOfRange { .. })
        ));
        assert!(matches!(
            Analysis::from_one_based_csr(3, &[0, 3, 5, 6], &ja),
            Err(KktError::InvalidStructure(_))
        ));
        assert!(matches!(Analysis::new(0, &[]), Err(KktError::Dimension(0))));
    }
}
