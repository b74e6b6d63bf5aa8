//! Navigation over the layout grid: 8-connected moves between walkable cell centres (no
//! cutting a solid corner), exact path lengths to every cell the simulation heads for, and A*
//! planning around temporarily blocked cells.
//!
//! Path lengths are kept only from the cells that are ever goals (pick faces, drop points,
//! charging pads): one row of distances per goal, computed in parallel, shared by every clone
//! of the world. Moves cost the same both ways, so a row also gives the distance from the
//! goal. A row covers the walkable cells of its goal's window: its zone widened by a margin
//! ([`ZoneGrid::window`]; the whole map with one zone), searched within the window only. The
//! memory grows with goals times cells per zone, not cells squared; a cell outside a goal's
//! window is measured by the octile distance, a lower bound of the path.

use crate::scenario::{Cell, Layout, ZoneGrid};
use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Path costs are integers in millimetres so A* can order them exactly.
const STRAIGHT_MM: u32 = 1000;
const DIAGONAL_MM: u32 = 1414;
/// No path.
const UNREACHABLE: u32 = u32::MAX;

/// The static navigation graph of a layout, built once per scenario and shared by every
/// world clone.
#[derive(Debug, Clone)]
pub struct NavGrid {
    width: usize,
    height: usize,
    /// Index of each cell among walkable cells (`u32::MAX` for solid cells).
    walk_index: Vec<u32>,
    walk_cells: Vec<Cell>,
    /// Neighbours of each walkable cell with the move's cost.
    neighbours: Vec<Vec<(u32, u32)>>,
    /// For each walkable cell, its row in `distance_mm` if it is a goal (`u32::MAX` if not).
    goal_row: Vec<u32>,
    /// Each goal row's window, where the row starts in `distance_mm`, and its goal cell (a
    /// walkable index).
    rows: Vec<(u32, usize, u32)>,
    /// The windows: the zones widened by a margin.
    windows: Vec<Window>,
    /// Goal rows one after the other: `distance_mm[start + w]` is the shortest path length
    /// within the row's window between its goal and the window's walkable cell w, in either
    /// direction.
    distance_mm: Vec<u32>,
    /// The longest finite distance between any two cells, metres.
    diameter_m: f32,
}

/// A rectangle of the map whose walkable cells a goal row covers.
#[derive(Debug, Clone)]
struct Window {
    /// Each walkable cell's (by walkable index) place in the window, `u32::MAX` outside; empty
    /// when the window is the whole map (the place is then the walkable index).
    local: Vec<u32>,
    /// Walkable cells in the window.
    cells: usize,
}

impl Window {
    /// Walkable cell `v`'s place in the window.
    fn place(&self, v: u32) -> Option<usize> {
        if self.local.is_empty() {
            return Some(v as usize);
        }
        let w = self.local[v as usize];
        (w != u32::MAX).then_some(w as usize)
    }
}

/// Single-source shortest path lengths from `source` over `neighbours` into `dist` (one entry
/// per walkable cell, filled with [`UNREACHABLE`] first).
fn dijkstra(neighbours: &[Vec<(u32, u32)>], source: u32, dist: &mut [u32]) {
    dijkstra_within(neighbours, source, dist, &|v| Some(v as usize));
}

/// [`dijkstra`] over the cells `place` gives a place (an index into `dist`), moving through
/// no other cell.
fn dijkstra_within(
    neighbours: &[Vec<(u32, u32)>],
    source: u32,
    dist: &mut [u32],
    place: &dyn Fn(u32) -> Option<usize>,
) {
    dist.fill(UNREACHABLE);
    let Some(s) = place(source) else {
        return;
    };
    dist[s] = 0;
    let mut heap = BinaryHeap::new();
    heap.push(Reverse((0u32, source)));
    while let Some(Reverse((d, u))) = heap.pop() {
        if d > dist[place(u).expect("only placed cells are pushed")] {
            continue;
        }
        for &(v, w) in &neighbours[u as usize] {
            let Some(pv) = place(v) else {
                continue;
            };
            let nd = d + w;
            if nd < dist[pv] {
                dist[pv] = nd;
                heap.push(Reverse((nd, v)));
            }
        }
    }
}

/// The octile distance (mm) between two cells: the path length with no obstacle, a lower
/// bound of every path.
fn octile_mm(a: Cell, b: Cell) -> u32 {
    let (dx, dy) = (a.col.abs_diff(b.col) as u32, a.row.abs_diff(b.row) as u32);
    let (long, short) = (dx.max(dy), dx.min(dy));
    STRAIGHT_MM * (long - short) + DIAGONAL_MM * short
}

/// The longest finite shortest path of the graph, exactly, without all pairs: per connected
/// component, bounds on every cell's eccentricity e(w) are narrowed by single-source passes
/// (from a cell v with eccentricity e: max(d(v, w), e - d(v, w)) <= e(w) <= e + d(v, w)),
/// alternating the cell with the largest upper bound and the one with the smallest lower
/// bound, until the largest lower bound meets the largest upper bound (Takes and Kosters,
/// "Determining the diameter of small world networks", 2011). Each pass makes one cell's
/// bounds exact, so it ends; on warehouse maps it takes a handful of passes.
fn diameter_mm(neighbours: &[Vec<(u32, u32)>]) -> u32 {
    let n = neighbours.len();
    let mut component = vec![u32::MAX; n];
    let mut best = 0u32;
    let mut dist = vec![UNREACHABLE; n];
    let mut lower = vec![0u64; n];
    let mut upper = vec![u64::MAX; n];
    for root in 0..n {
        if component[root] != u32::MAX {
            continue;
        }
        // The component of `root`, by a search over the moves.
        let mut members = vec![root as u32];
        component[root] = root as u32;
        let mut k = 0;
        while k < members.len() {
            let u = members[k] as usize;
            k += 1;
            for &(v, _) in &neighbours[u] {
                if component[v as usize] == u32::MAX {
                    component[v as usize] = root as u32;
                    members.push(v);
                }
            }
        }
        members.sort_unstable();
        let mut pick_high = true;
        loop {
            let (mut low_best, mut up_best) = (0u64, 0u64);
            for &m in &members {
                low_best = low_best.max(lower[m as usize]);
                up_best = up_best.max(upper[m as usize]);
            }
            if low_best >= up_best {
                best = best.max(low_best as u32);
                break;
            }
            // A cell whose bounds are not yet exact: the largest upper bound, or the
            // smallest lower bound (the first of equals).
            let open = members
                .iter()
                .copied()
                .filter(|&m| lower[m as usize] < upper[m as usize]);
            let v = match pick_high {
                true => open.max_by_key(|&m| (upper[m as usize], Reverse(m))),
                false => open.min_by_key(|&m| (lower[m as usize], m)),
            }
            .expect("open bounds leave a cell to measure");
            pick_high = !pick_high;
            dijkstra(neighbours, v, &mut dist);
            let e = members
                .iter()
                .map(|&m| u64::from(dist[m as usize]))
                .max()
                .unwrap_or(0);
            for &m in &members {
                let d = u64::from(dist[m as usize]);
                let w = m as usize;
                lower[w] = lower[w].max(d.max(e - d));
                upper[w] = upper[w].min(e + d);
            }
        }
    }
    best
}

impl NavGrid {
    /// Builds the graph, the path lengths from every goal cell within its zone's window (in
    /// parallel) and the map's diameter.
    pub fn new(layout: &Layout, zones: &ZoneGrid) -> NavGrid {
        let (width, height) = (layout.width, layout.height);
        let mut walk_index = vec![u32::MAX; width * height];
        let mut walk_cells = Vec::new();
        for row in 0..height {
            for col in 0..width {
                if layout.is_walkable(col as isize, row as isize) {
                    walk_index[row * width + col] = walk_cells.len() as u32;
                    walk_cells.push(Cell { col, row });
                }
            }
        }
        let neighbours = walk_cells
            .iter()
            .map(|c| {
                let (col, row) = (c.col as isize, c.row as isize);
                let mut out = Vec::with_capacity(8);
                for dr in -1..=1isize {
                    for dc in -1..=1isize {
                        if (dc, dr) == (0, 0) || !layout.is_walkable(col + dc, row + dr) {
                            continue;
                        }
                        let diagonal = dc != 0 && dr != 0;
                        if diagonal
                            && !(layout.is_walkable(col + dc, row)
                                && layout.is_walkable(col, row + dr))
                        {
                            continue;
                        }
                        let idx = walk_index[(row + dr) as usize * width + (col + dc) as usize];
                        out.push((idx, if diagonal { DIAGONAL_MM } else { STRAIGHT_MM }));
                    }
                }
                out
            })
            .collect::<Vec<_>>();
        let n = walk_cells.len();
        let windows: Vec<Window> = (0..zones.count())
            .map(|z| {
                let (col0, row0, col1, row1) = zones.window(z, width, height);
                if (col0, row0, col1, row1) == (0, 0, width, height) {
                    return Window {
                        local: Vec::new(),
                        cells: n,
                    };
                }
                let mut local = vec![u32::MAX; n];
                let mut cells = 0;
                for (i, c) in walk_cells.iter().enumerate() {
                    if (col0..col1).contains(&c.col) && (row0..row1).contains(&c.row) {
                        local[i] = cells as u32;
                        cells += 1;
                    }
                }
                Window { local, cells }
            })
            .collect();
        // The goals: every cell a robot is sent to, each with its zone's window.
        let mut goal_row = vec![u32::MAX; n];
        let mut rows = Vec::new();
        let mut entries = 0;
        for &cell in layout
            .pick_faces
            .iter()
            .chain(&layout.drop_points)
            .chain(&layout.charging_pads)
        {
            let i = walk_index[cell.row * width + cell.col];
            if i != u32::MAX && goal_row[i as usize] == u32::MAX {
                goal_row[i as usize] = rows.len() as u32;
                let window = zones.zone_of(cell.col, cell.row, width, height);
                rows.push((window as u32, entries, i));
                entries += windows[window].cells;
            }
        }
        let mut distance_mm = vec![UNREACHABLE; entries];
        let mut chunks = Vec::with_capacity(rows.len());
        let mut rest = &mut distance_mm[..];
        for &(window, _, _) in &rows {
            let (row, tail) = rest.split_at_mut(windows[window as usize].cells);
            chunks.push(row);
            rest = tail;
        }
        chunks
            .into_par_iter()
            .zip(rows.par_iter())
            .for_each(|(row, &(window, _, goal))| {
                let window = &windows[window as usize];
                dijkstra_within(&neighbours, goal, row, &|v| window.place(v));
            });
        let diameter_m = (diameter_mm(&neighbours) as f32 / 1000.0).max(1.0);
        NavGrid {
            width,
            height,
            walk_index,
            walk_cells,
            neighbours,
            goal_row,
            rows,
            windows,
            distance_mm,
            diameter_m,
        }
    }

    /// Path length (mm) between goal row `row` and walkable cell `b`: the table's within the
    /// goal's window, the octile lower bound outside it.
    fn row_length(&self, row: usize, b: u32) -> u32 {
        let (window, start, goal) = self.rows[row];
        match self.windows[window as usize].place(b) {
            Some(w) => self.distance_mm[start + w],
            None => octile_mm(self.walk_cells[goal as usize], self.walk_cells[b as usize]),
        }
    }

    /// A lookup of path lengths (mm) from walkable cell `cell` to every walkable cell: its
    /// row of the table if it is a goal, else a search of its own (the simulation never asks
    /// for one).
    fn lengths_from(&self, cell: u32) -> Lengths<'_> {
        match self.goal_row[cell as usize] {
            u32::MAX => {
                let mut dist = vec![UNREACHABLE; self.walk_cells.len()];
                dijkstra(&self.neighbours, cell, &mut dist);
                Lengths::Owned(dist)
            }
            row => {
                let (window, start, _) = self.rows[row as usize];
                let w = &self.windows[window as usize];
                Lengths::Row {
                    grid: self,
                    row: row as usize,
                    window: w,
                    lengths: &self.distance_mm[start..start + w.cells],
                }
            }
        }
    }

    /// Shortest path length (mm) between walkable cells `a` and `b`, from whichever is a goal
    /// (lengths are the same both ways).
    fn distance_mm(&self, a: u32, b: u32) -> u32 {
        match (self.goal_row[a as usize], self.goal_row[b as usize]) {
            (row, u32::MAX) if row != u32::MAX => self.row_length(row as usize, b),
            (_, u32::MAX) => self.lengths_from(b).get(a),
            (_, row) => self.row_length(row as usize, a),
        }
    }

    /// Bytes of the path-length table.
    pub fn table_bytes(&self) -> usize {
        self.distance_mm.len() * std::mem::size_of::<u32>()
    }

    fn index(&self, cell: Cell) -> Option<u32> {
        if cell.col >= self.width || cell.row >= self.height {
            return None;
        }
        let i = self.walk_index[cell.row * self.width + cell.col];
        (i != u32::MAX).then_some(i)
    }

    /// Shortest path length in metres between two walkable cells (`None` if either is solid
    /// or they are not connected).
    pub fn distance_m(&self, from: Cell, to: Cell) -> Option<f32> {
        let (a, b) = (self.index(from)?, self.index(to)?);
        let d = self.distance_mm(a, b);
        (d != UNREACHABLE).then(|| d as f32 / 1000.0)
    }

    /// Of `candidates` (a cell and what it stands for), the one nearest `from` by path, with
    /// that path's length (m); unreachable ones are skipped, and the first of equals wins.
    pub fn nearest<T>(
        &self,
        from: Cell,
        candidates: impl IntoIterator<Item = (Cell, T)>,
    ) -> Option<(f32, T)> {
        candidates
            .into_iter()
            .filter_map(|(cell, t)| Some((self.distance_m(from, cell)?, t)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// The cells one move away from `cell`.
    pub fn neighbours(&self, cell: Cell) -> impl Iterator<Item = Cell> + '_ {
        let list = self
            .index(cell)
            .map_or(&[][..], |i| &self.neighbours[i as usize][..]);
        list.iter().map(|&(v, _)| self.walk_cells[v as usize])
    }

    /// The longest finite distance in the map (at least 1 m), for normalising observations.
    pub fn diameter_m(&self) -> f32 {
        self.diameter_m
    }

    /// A* from `from` to `to` avoiding cells for which `blocked` is true (the start and the
    /// goal are never blocked). Returns the cells after `from`, ending with `to`.
    pub fn plan(&self, from: Cell, to: Cell, blocked: impl Fn(Cell) -> bool) -> Option<Vec<Cell>> {
        let (start, goal) = (self.index(from)?, self.index(to)?);
        // The goal's row of path lengths: the static distance is the heuristic.
        let to_goal = self.lengths_from(goal);
        let (path, _cost) = pathfinding::prelude::astar(
            &start,
            |&u| {
                let here = self.walk_cells[u as usize];
                self.neighbours[u as usize]
                    .iter()
                    .filter(|&&(v, _)| {
                        let there = self.walk_cells[v as usize];
                        // A diagonal move also sweeps past its two corner cells.
                        let corners_clear = here.col == there.col
                            || here.row == there.row
                            || !(blocked(Cell {
                                col: here.col,
                                row: there.row,
                            }) || blocked(Cell {
                                col: there.col,
                                row: here.row,
                            }));
                        corners_clear && (v == goal || !blocked(there))
                    })
                    .copied()
                    .collect::<Vec<_>>()
            },
            // The static distance is an exact lower bound of the path around blocked cells.
            |&u| to_goal.get(u),
            |&u| u == goal,
        )?;
        Some(
            path[1..]
                .iter()
                .map(|&i| self.walk_cells[i as usize])
                .collect(),
        )
    }
}

/// Path lengths from one cell: a goal's row of the table, or a search's own.
enum Lengths<'a> {
    Row {
        grid: &'a NavGrid,
        row: usize,
        window: &'a Window,
        lengths: &'a [u32],
    },
    Owned(Vec<u32>),
}

impl Lengths<'_> {
    /// The length (mm) to walkable cell `v`.
    fn get(&self, v: u32) -> u32 {
        match self {
            Lengths::Row {
                grid,
                row,
                window,
                lengths,
            } => match window.place(v) {
                Some(w) => lengths[w],
                None => grid.row_length(*row, v),
            },
            Lengths::Owned(dist) => dist[v as usize],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(map: &str) -> NavGrid {
        NavGrid::new(&Layout::parse(map).unwrap(), &ZoneGrid::default())
    }

    #[test]
    fn distances_use_diagonals_but_not_through_corners() {
        let g = grid("#####\n#...#\n#.R.#\n#...#\n#####\n");
        let c = |col, row| Cell { col, row };
        assert_eq!(g.distance_m(c(1, 1), c(3, 1)), Some(2.0));
        // Around the rack: the diagonal past its corner is not allowed.
        assert_eq!(g.distance_m(c(1, 2), c(3, 2)), Some(4.0));
        assert_eq!(g.distance_m(c(1, 1), c(3, 3)), Some(4.0));
        assert_eq!(
            g.distance_m(c(1, 1), c(2, 2)),
            None,
            "a rack cell has no distance"
        );
    }

    /// Every pair's path length by a search from every cell, and the longest finite one.
    fn brute_force(g: &NavGrid) -> (Vec<u32>, u32) {
        let n = g.walk_cells.len();
        let mut all = vec![UNREACHABLE; n * n];
        for a in 0..n {
            dijkstra(&g.neighbours, a as u32, &mut all[a * n..(a + 1) * n]);
        }
        let longest = all.iter().copied().filter(|&d| d != UNREACHABLE).max();
        (all, longest.unwrap_or(0))
    }

    #[test]
    fn goal_rows_and_the_diameter_equal_all_pairs_on_every_shipped_layout() {
        let dir = crate::checkout().join("assets/layouts");
        for name in ["warehouse2", "warehouse4", "warehouse8", "warehouse16"] {
            let text = std::fs::read_to_string(dir.join(format!("{name}.txt"))).unwrap();
            let g = NavGrid::new(&Layout::parse(&text).unwrap(), &ZoneGrid::default());
            let (all, longest) = brute_force(&g);
            let n = g.walk_cells.len();
            assert_eq!(diameter_mm(&g.neighbours), longest, "{name}");
            for a in 0..n as u32 {
                for b in 0..n as u32 {
                    assert_eq!(
                        g.distance_mm(a, b),
                        all[a as usize * n + b as usize],
                        "{name}: {a} to {b}"
                    );
                }
            }
            assert!(
                g.table_bytes() < n * n * 4,
                "{name}: rows only for the goals"
            );
        }
    }

    /// On a zoned map, a goal's row within its zone's window gives the whole map's path
    /// lengths for every cell of its zone (the margin's cells may differ), and outside the
    /// window a lower bound of them.
    #[test]
    fn zone_windows_keep_the_exact_lengths_within_each_zone() {
        let dir = crate::checkout();
        let text = std::fs::read_to_string(dir.join("assets/layouts/warehouse64.txt")).unwrap();
        let layout = Layout::parse(&text).unwrap();
        let zones = ZoneGrid {
            columns: 4,
            rows: 2,
        };
        let whole = NavGrid::new(&layout, &ZoneGrid::default());
        let zoned = NavGrid::new(&layout, &zones);
        assert!(zoned.table_bytes() * 4 < whole.table_bytes());
        let zone = |c: Cell| zones.zone_of(c.col, c.row, layout.width, layout.height);
        let (mut exact, mut bounded) = (0, 0);
        for (a, &goal) in whole.walk_cells.iter().enumerate() {
            if whole.goal_row[a] == u32::MAX {
                continue;
            }
            for (b, &cell) in whole.walk_cells.iter().enumerate() {
                let (w, z) = (
                    whole.distance_mm(a as u32, b as u32),
                    zoned.distance_mm(a as u32, b as u32),
                );
                if zone(cell) == zone(goal) {
                    assert_eq!(z, w, "{goal} to {cell}");
                    exact += 1;
                } else {
                    assert!(z <= w, "{goal} to {cell}: {z} above {w}");
                    bounded += 1;
                }
            }
        }
        assert!(exact > 100_000 && bounded > 100_000, "{exact} {bounded}");
    }

    #[test]
    fn the_diameter_is_exact_on_maps_with_islands_and_detours() {
        for map in [
            "#######\n#.....#\n#.RRR.#\n#...R.#\n#RR.R.#\n#.....#\n#######\n",
            // Two components, the longer one second.
            "##########\n#..#.....#\n#..#.RRR.#\n####.....#\n##########\n",
            "###\n#.#\n###\n",
            "##########\n#........#\n#RRRRRRR.#\n#........#\n#.RRRRRRR#\n#........#\n##########\n",
        ] {
            let g = grid(map);
            let (_, longest) = brute_force(&g);
            assert_eq!(diameter_mm(&g.neighbours), longest, "{map}");
        }
    }

    #[test]
    fn plan_detours_around_blocked_cells() {
        let g = grid("#####\n#...#\n#...#\n#...#\n#####\n");
        let c = |col, row| Cell { col, row };
        let direct = g.plan(c(1, 2), c(3, 2), |_| false).unwrap();
        assert_eq!(direct, vec![c(2, 2), c(3, 2)]);
        let detour = g.plan(c(1, 2), c(3, 2), |cell| cell == c(2, 2)).unwrap();
        // Diagonals past the blocked cell's corners are not allowed either: up, over, down.
        assert_eq!(detour.len(), 4, "{detour:?}");
        assert!(!detour.contains(&c(2, 2)));
        assert_eq!(*detour.last().unwrap(), c(3, 2));
    }
}
