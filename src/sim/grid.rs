//! Navigation over the layout grid: 8-connected moves between walkable cell centres (no
//! cutting a solid corner), exact path lengths between every pair of cells, and A* planning
//! around temporarily blocked cells.

use crate::scenario::{Cell, Layout};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Path costs are integers in millimetres so A* can order them exactly.
const STRAIGHT_MM: u32 = 1000;
const DIAGONAL_MM: u32 = 1414;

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
    /// `distance_mm[a * n + b]`: shortest path length between walkable cells a and b.
    distance_mm: Vec<u32>,
    /// The longest finite distance, metres.
    diameter_m: f32,
}

impl NavGrid {
    /// Builds the graph and all pairwise distances (a Dijkstra from every walkable cell).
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
        let mut distance_mm = vec![u32::MAX; n * n];
        let mut heap = BinaryHeap::new();
        for source in 0..n {
            let dist = &mut distance_mm[source * n..(source + 1) * n];
            dist[source] = 0;
            heap.push(Reverse((0u32, source as u32)));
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
        let diameter_m = distance_mm
            .iter()
            .filter(|&&d| d != u32::MAX)
            .max()
            .map_or(1.0, |&d| (d as f32 / 1000.0).max(1.0));
        NavGrid {
            width,
            height,
            walk_index,
            walk_cells,
            neighbours,
            distance_mm,
            diameter_m,
        }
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
        let d = self.distance_mm[a as usize * self.walk_cells.len() + b as usize];
        (d != u32::MAX).then(|| d as f32 / 1000.0)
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
        let n = self.walk_cells.len();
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
            |&u| self.distance_mm[u as usize * n + goal as usize],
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
