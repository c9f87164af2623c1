//! Greedy label placement in pixel space: each label is put at the first
//! candidate position around its anchor (8 directions, growing distances)
//! whose box overlaps no marker, no label placed before and stays inside
//! the plot; failing that, at the candidate with the least overlap. Labels
//! moved away from their anchor get a leader line.
//!
//! References: J. Christensen, J. Marks, S. Shieber, "An empirical study of
//! algorithms for point-feature label placement", ACM Transactions on
//! Graphics 14(3), 1995 (the candidate-position model; this is its greedy
//! variant).

/// An axis-aligned box `[x0, y0, x1, y1]` in pixels.
pub(crate) type PxBox = [f64; 4];

/// A placed label: the centre of its box and whether a leader line from
/// the anchor is needed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placed {
    pub(crate) centre: (f64, f64),
    pub(crate) leader: bool,
}

pub(crate) struct Placer {
    bounds: PxBox,
    taken: Vec<PxBox>,
}

fn overlap(a: &PxBox, b: &PxBox) -> f64 {
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    w * h
}

impl Placer {
    pub(crate) fn new(width: f64, height: f64) -> Self {
        Self {
            bounds: [0.0, 0.0, width, height],
            taken: Vec::new(),
        }
    }

    /// Marks a disc of radius `r` at `p` as occupied.
    pub(crate) fn block(&mut self, p: (f64, f64), r: f64) {
        self.taken.push([p.0 - r, p.1 - r, p.0 + r, p.1 + r]);
    }

    /// Places a `w × h` label for the marker of radius `r` at `anchor`.
    pub(crate) fn place(&mut self, anchor: (f64, f64), w: f64, h: f64, r: f64) -> Placed {
        // Directions: NE, E, SE, N, S, NW, W, SW (screen y grows down).
        const DIRS: [(f64, f64); 8] = [
            (1.0, -1.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, -1.0),
            (0.0, 1.0),
            (-1.0, -1.0),
            (-1.0, 0.0),
            (-1.0, 1.0),
        ];
        let mut best: Option<(f64, PxBox, bool)> = None;
        for (ring, gap) in [3.0, 16.0, 34.0, 58.0, 90.0].into_iter().enumerate() {
            for (dx, dy) in DIRS {
                let d = r + gap;
                // The box touches the point at distance d in direction (dx, dy).
                let cx = anchor.0 + dx * (d + w / 2.0);
                let cy = anchor.1 + dy * (d + h / 2.0);
                let b = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
                let inside = [
                    (self.bounds[0] - b[0]).max(0.0),
                    (self.bounds[1] - b[1]).max(0.0),
                    (b[2] - self.bounds[2]).max(0.0),
                    (b[3] - self.bounds[3]).max(0.0),
                ];
                let out = (inside[0] + inside[2]) * h + (inside[1] + inside[3]) * w;
                let hit: f64 = self.taken.iter().map(|t| overlap(t, &b)).sum();
                // Far rings cost a little, so near positions win ties.
                let score = 4.0 * out + hit + ring as f64 * 2.0;
                if out == 0.0 && hit == 0.0 {
                    self.taken.push(b);
                    return Placed {
                        centre: (cx, cy),
                        leader: ring >= 1,
                    };
                }
                if best.as_ref().is_none_or(|(s, _, _)| score < *s) {
                    best = Some((score, b, ring >= 1));
                }
            }
        }
        let (_, b, leader) = best.unwrap_or((0.0, [anchor.0, anchor.1, anchor.0, anchor.1], false));
        self.taken.push(b);
        Placed {
            centre: (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])),
            leader,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_of_coincident_points_do_not_overlap() {
        let mut p = Placer::new(400.0, 400.0);
        let anchor = (200.0, 200.0);
        p.block(anchor, 8.0);
        let boxes: Vec<PxBox> = (0..6)
            .map(|_| {
                let q = p.place(anchor, 30.0, 18.0, 8.0);
                [
                    q.centre.0 - 15.0,
                    q.centre.1 - 9.0,
                    q.centre.0 + 15.0,
                    q.centre.1 + 9.0,
                ]
            })
            .collect();
        for (i, a) in boxes.iter().enumerate() {
            assert!(overlap(a, &[192.0, 192.0, 208.0, 208.0]) == 0.0);
            for b in &boxes[i + 1..] {
                assert!(overlap(a, b) == 0.0, "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn a_label_at_the_border_stays_inside() {
        let mut p = Placer::new(100.0, 100.0);
        let q = p.place((98.0, 2.0), 40.0, 18.0, 6.0);
        assert!(
            q.centre.0 + 20.0 <= 100.0 && q.centre.1 - 9.0 >= 0.0,
            "{q:?}"
        );
    }
}
