//! Navigation over the layout grid: 8-connected moves between walkable cell centres (no
//! cutting a solid corner), exact path lengths to every cell the simulation heads for, and A*
//! planning around temporarily blocked cells.
//!
//! Path lengths are kept only from the cells that are ever goals (pick faces, drop points,
//! charging pads): one row of distances to every walkable cell per goal, computed in parallel,
//! shared by every clone of the world. Moves cost the same both ways, so a row also gives the
//! distance from the goal. The memory grows with goals times cells, not cells squared.

use crate::scenario::{Cell, Layout};
use rayon::prelude::*;
use std::borrow::Cow;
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
    /// `distance_mm[row * n + b]`: shortest path length between goal `row` and walkable cell
    /// b, in either direction.
    distance_mm: Vec<u32>,
    /// The longest finite distance between any two cells, metres.
    diameter_m: f32,
}

/// Single-source shortest path lengths from `source` over `neighbours` into `dist` (one entry
/// per walkable cell, filled with [`UNREACHABLE`] first).
fn dijkstra(neighbours: &[Vec<(u32, u32)>], source: u32, dist: &mut [u32]) {
    dist.fill(UNREACHABLE);
    dist[source as usize] = 0;
    let mut heap = BinaryHeap::new();
    heap.push(Reverse((0u32, source)));
    while let Some(Reverse((d, u))) = heap.pop() {
        if d > dist[u as usize] {
            continue;
        }
        for &(v, w) in &neighbours[u as usize] {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                heap.push(Reverse((nd, v)));
            }
        }
    }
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
    /// Builds the graph, the path lengths from every goal cell (in parallel) and the map's
    /// diameter.
    pub fn new(layout: &Layout) -> NavGrid {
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
        // The goals: every cell a robot is sent to.
        let mut goal_row = vec![u32::MAX; n];
        let mut goals = Vec::new();
        for &cell in layout
            .pick_faces
            .iter()
            .chain(&layout.drop_points)
            .chain(&layout.charging_pads)
        {
            let i = walk_index[cell.row * width + cell.col];
            if i != u32::MAX && goal_row[i as usize] == u32::MAX {
                goal_row[i as usize] = goals.len() as u32;
                goals.push(i);
            }
        }
        let mut distance_mm = vec![UNREACHABLE; goals.len() * n];
        if n > 0 {
            distance_mm
                .par_chunks_mut(n)
                .zip(goals.par_iter())
                .for_each(|(row, &goal)| dijkstra(&neighbours, goal, row));
        }
        let diameter_m = (diameter_mm(&neighbours) as f32 / 1000.0).max(1.0);
        NavGrid {
            width,
            height,
            walk_index,
            walk_cells,
            neighbours,
            goal_row,
            distance_mm,
            diameter_m,
        }
    }

    /// Path lengths (mm) from walkable cell `cell` to every walkable cell: its row of the table
    /// if it is a goal, else a search of its own (the simulation never asks for one).
    fn lengths_from(&self, cell: u32) -> Cow<'_, [u32]> {
        let n = self.walk_cells.len();
        match self.goal_row[cell as usize] {
            u32::MAX => {
                let mut dist = vec![UNREACHABLE; n];
                dijkstra(&self.neighbours, cell, &mut dist);
                Cow::Owned(dist)
            }
            row => Cow::Borrowed(&self.distance_mm[row as usize * n..(row as usize + 1) * n]),
        }
    }

    /// Shortest path length (mm) between walkable cells `a` and `b`, from whichever is a goal
    /// (lengths are the same both ways).
    fn distance_mm(&self, a: u32, b: u32) -> u32 {
        match self.goal_row[b as usize] == u32::MAX && self.goal_row[a as usize] != u32::MAX {
            true => self.lengths_from(a)[b as usize],
            false => self.lengths_from(b)[a as usize],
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
            |&u| to_goal[u as usize],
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

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(map: &str) -> NavGrid {
        NavGrid::new(&Layout::parse(map).unwrap())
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
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/layouts");
        for name in ["warehouse2", "warehouse4", "warehouse8", "warehouse16"] {
            let text = std::fs::read_to_string(dir.join(format!("{name}.txt"))).unwrap();
            let g = NavGrid::new(&Layout::parse(&text).unwrap());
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
