//! The layer's own grains as tracers: the small grains at the surface where the large grains
//! started, followed by the large grains' trapping rules (`kinkseg analyze SIMDIR` writes them
//! to `analysis/tracers/`), so that the large grains' numbers have a reference.

use crate::analysis::trapping::Track;

use super::simdir::StrobeTable;

impl StrobeTable {
    /// The small grains (species 0) that sit at the surface at the first strobe, within the x
    /// range `x_range_m`, as tracks: tracers of the layer, for the large grains' statistics to
    /// be held against (the paper: below a diameter ratio of 1.12 impurities move like the layer's
    /// grains). At the surface: the grain's top within `band_m` of the highest top in its column
    /// (`column_m` wide) at that strobe. Ids ascending.
    pub fn surface_tracer_tracks(
        &self,
        x_range_m: (f64, f64),
        column_m: f64,
        band_m: f64,
    ) -> Vec<Track> {
        let first = self.frame.iter().copied().min().unwrap_or(0);
        let rows: Vec<usize> = (0..self.frame.len())
            .filter(|&i| self.frame[i] == first && self.species[i] == 0)
            .collect();
        let col = |x: f64| (x / column_m).floor() as i64;
        let mut top: std::collections::BTreeMap<i64, f64> = std::collections::BTreeMap::new();
        for &i in &rows {
            let t = self.z_m[i] + self.radius_m[i];
            let e = top.entry(col(self.x_m[i])).or_insert(t);
            *e = e.max(t);
        }
        let chosen: std::collections::BTreeSet<u32> = rows
            .iter()
            .filter(|&&i| {
                let x = self.x_m[i];
                x >= x_range_m.0
                    && x <= x_range_m.1
                    && self.z_m[i] + self.radius_m[i] >= top[&col(x)] - band_m
            })
            .map(|&i| self.id[i])
            .collect();
        Track::group(
            (0..self.frame.len())
                .filter(|&i| self.species[i] == 0 && chosen.contains(&self.id[i]))
                .map(|i| {
                    (
                        u64::from(self.id[i]),
                        u64::from(self.frame[i]),
                        self.x_m[i],
                        self.y_m[i],
                    )
                }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two columns of small grains three deep and one large grain: the tracers are the top
    /// grain of each column inside the x range, followed over both strobes; the large grain and
    /// the buried ones are not tracers.
    #[test]
    fn surface_tracers_are_the_top_small_grains_in_the_range() {
        let mut t = StrobeTable::default();
        let mut id = 0;
        for frame in 0..2u32 {
            id = 0;
            for cx in [0.5, 1.5, 5.5] {
                for k in 0..3 {
                    t.frame.push(frame);
                    t.t_s.push(f64::from(frame));
                    t.id.push(id);
                    t.species.push(0);
                    t.radius_m.push(0.5);
                    t.x_m.push(cx + 0.1 * f64::from(frame));
                    t.y_m.push(0.0);
                    t.z_m.push(0.5 + f64::from(k));
                    id += 1;
                }
            }
            t.frame.push(frame);
            t.t_s.push(f64::from(frame));
            t.id.push(id);
            t.species.push(1);
            t.radius_m.push(1.5);
            t.x_m.push(1.0);
            t.y_m.push(0.0);
            t.z_m.push(4.0);
        }
        assert_eq!(id, 9);
        let tracks = t.surface_tracer_tracks((0.0, 2.0), 1.0, 0.25);
        let ids: Vec<u64> = tracks.iter().map(|k| k.id).collect();
        assert_eq!(ids, vec![2, 5], "the top grain of each column in 0–2 m");
        assert_eq!(tracks[0].frame, vec![0, 1]);
        assert!((tracks[1].x[1] - 1.6).abs() < 1e-12);
    }
}
