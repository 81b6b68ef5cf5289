//! Gaze-Map's numeric core: Algorithm 4's step (the fixation test on a run of gaze foci, the
//! mixture's density test, the creation or reinforcement of a component, the decay) and the
//! gaze focus along the head's line of sight. `actors/gaze/gazemap.py` and `gazefocus.py`
//! hold the parameters' meaning and the choices; this is their arithmetic, done in the same
//! order as the Python it replaced.
//!
//! True weights are stored times a running scale, so the per-step decay multiplies one float;
//! the scale is folded back into the weights before it underflows.

use crate::pyfloat::py_min;
use std::f64::consts::PI;

const RESCALE_BELOW: f64 = 1e-100;

fn norm_const() -> f64 {
    (2.0 * PI).powf(1.5)
}

/// Algorithm 4's parameters (`GazeMapParams`, checked there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MapParams {
    pub epsilon: f64,
    pub nu: usize,
    pub w0: f64,
    pub sigma0: f64,
    pub delta0: f64,
    pub eta_w: f64,
    pub d0: f64,
    pub eta_sigma: f64,
    pub sigma_max: f64,
    pub eta_mu: f64,
    pub beta: f64,
    pub beta_r: f64,
    pub recency_step: f64,
    pub max_components: usize,
    pub min_weight: f64,
}

impl Default for MapParams {
    fn default() -> Self {
        MapParams {
            epsilon: 0.08,
            nu: 6,
            w0: 1.0,
            sigma0: 0.05,
            delta0: 5.0,
            eta_w: 1.0,
            d0: 0.05,
            eta_sigma: 0.01,
            sigma_max: 0.15,
            eta_mu: 0.05,
            beta: 0.02,
            beta_r: 0.0,
            recency_step: 0.5,
            max_components: 32,
            min_weight: 1e-3,
        }
    }
}

/// What one step did (`GazeEvent`, in this order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    None = 0,
    Gathering = 1,
    Created = 2,
    Updated = 3,
}

/// One component, weights as stored (times the map's scales).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Component {
    pub id: i64,
    pub w: f64,
    pub mu: [f64; 3],
    pub sigma: f64,
    pub w_r: f64,
    pub t: f64,
    peak: f64,
    neg_half_inv_s2: f64,
}

impl Component {
    fn set_sigma(&mut self, sigma: f64) {
        self.sigma = sigma;
        self.peak = 1.0 / (norm_const() * sigma.powf(3.0));
        self.neg_half_inv_s2 = -0.5 / (sigma * sigma);
    }
}

/// The current run of foci: the weighted sums (weights j + 1) for the fixation test, the
/// plain sums for H_g, and how many consecutive points passed the test.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Run {
    count: u64,
    passes: usize,
    sw: f64,
    s: [f64; 3],
    ws: [f64; 3],
}

impl Run {
    fn reset(&mut self) {
        *self = Run::default();
    }

    /// Test `g` against the weighted mean of the run and add it; false when it broke the run
    /// (it then starts the next run as its first point).
    fn extend(&mut self, g: [f64; 3], epsilon: f64) -> bool {
        if self.count > 0 {
            let sw = self.sw;
            let d = [
                g[0] - self.ws[0] / sw,
                g[1] - self.ws[1] / sw,
                g[2] - self.ws[2] / sw,
            ];
            if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= epsilon * epsilon {
                self.reset();
                self.add(g);
                return false;
            }
            self.passes += 1;
        }
        self.add(g);
        self.count > 1
    }

    fn add(&mut self, g: [f64; 3]) {
        self.count += 1;
        let k = self.count as f64;
        self.sw += k;
        for ((w, s), c) in self.ws.iter_mut().zip(self.s.iter_mut()).zip(g) {
            *w += k * c;
            *s += c;
        }
    }

    fn mean(&self) -> [f64; 3] {
        let c = self.count as f64;
        [self.s[0] / c, self.s[1] / c, self.s[2] / c]
    }
}

/// Algorithm 4's state; time is passed in.
#[derive(Clone, Debug)]
pub struct GazeMap {
    p: MapParams,
    comps: Vec<Component>,
    next_id: i64,
    scale: f64,
    scale_r: f64,
    min_stored: f64,
    run: Run,
    /// The id of the component the last fixation created or reinforced.
    pub last_component: Option<i64>,
    /// New components start at `sigma0` times this (capped at `sigma_max`) when above 1.
    pub spread_scale: f64,
}

fn first_extreme(values: impl Iterator<Item = f64>, better: impl Fn(f64, f64) -> bool) -> usize {
    // numpy's argmin/argmax: the first of equals, and the first NaN wins outright
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in values.enumerate() {
        match best {
            None => best = Some((i, v)),
            Some((_, b)) if b.is_nan() => break,
            Some(_) if v.is_nan() => {
                best = Some((i, v));
                break;
            }
            Some((_, b)) if better(v, b) => best = Some((i, v)),
            _ => {}
        }
    }
    best.map_or(0, |(i, _)| i)
}

impl GazeMap {
    pub fn new(p: MapParams) -> Self {
        GazeMap {
            p,
            comps: Vec::with_capacity(p.max_components),
            next_id: 0,
            scale: 1.0,
            scale_r: 1.0,
            min_stored: f64::INFINITY,
            run: Run::default(),
            last_component: None,
            spread_scale: 1.0,
        }
    }

    pub fn len(&self) -> usize {
        self.comps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.comps.is_empty()
    }

    /// One loop of Algorithm 4 with gaze focus `focus` (None: no focus, the run ends). The
    /// caller has checked that a focus is finite.
    pub fn step(&mut self, focus: Option<[f64; 3]>, now: f64) -> Event {
        let mut event = Event::None;
        match focus {
            None => self.run.reset(),
            Some(g) => {
                if self.run.extend(g, self.p.epsilon) {
                    event = Event::Gathering;
                    if self.run.passes >= self.p.nu {
                        event = self.fixate(self.run.mean(), now);
                    }
                }
            }
        }
        self.decay();
        event
    }

    fn fixate(&mut self, h: [f64; 3], now: f64) -> Event {
        if self.comps.is_empty() {
            self.add(h, now);
            return Event::Created;
        }
        let d2: Vec<f64> = self
            .comps
            .iter()
            .map(|c| {
                let (a, b, e) = (c.mu[0] - h[0], c.mu[1] - h[1], c.mu[2] - h[2]);
                a * a + b * b + e * e
            })
            .collect();
        // the scale multiplies both sides of the test, so stored weights do
        let rho: f64 = self
            .comps
            .iter()
            .zip(&d2)
            .map(|(c, &d)| c.w * c.peak * (d * c.neg_half_inv_s2).exp())
            .sum();
        let total: f64 = self.comps.iter().map(|c| c.w).sum();
        if rho < self.p.delta0 * total {
            self.add(h, now);
            return Event::Created;
        }
        let k = first_extreme(d2.iter().copied(), |v, b| v < b);
        let d = d2[k].sqrt();
        let recency = self.next_recency();
        let (p, scale) = (self.p, self.scale);
        let c = &mut self.comps[k];
        let s = c.sigma;
        c.w += p.eta_w * (-0.5 * d * d / (s * s)).exp() / scale;
        c.w_r = recency;
        c.t = now;
        if d < p.d0 {
            c.set_sigma(py_min(p.sigma_max, s + p.eta_sigma * d));
        } else {
            for (m, g) in c.mu.iter_mut().zip(h) {
                *m += p.eta_mu * (g - *m);
            }
        }
        self.last_component = Some(c.id);
        self.min_stored = self.min_weight_stored();
        Event::Updated
    }

    fn min_weight_stored(&self) -> f64 {
        self.comps
            .iter()
            .map(|c| c.w)
            .fold(f64::INFINITY, |a, w| if w < a { w } else { a })
    }

    fn next_recency(&self) -> f64 {
        let top = if self.comps.is_empty() {
            0.0
        } else {
            self.comps[first_extreme(self.comps.iter().map(|c| c.w_r), |v, b| v > b)].w_r
                * self.scale_r
        };
        (top + self.p.recency_step) / self.scale_r
    }

    fn add(&mut self, h: [f64; 3], now: f64) {
        let p = self.p;
        if self.comps.len() == p.max_components {
            self.remove(self.weakest());
        }
        let w_r = self.next_recency();
        let spread = self.spread_scale;
        let sigma = if spread <= 1.0 {
            p.sigma0
        } else {
            py_min(p.sigma_max, p.sigma0 * spread)
        };
        let mut c = Component {
            id: self.next_id,
            w: p.w0 / self.scale,
            mu: h,
            sigma,
            w_r,
            t: now,
            peak: 0.0,
            neg_half_inv_s2: 0.0,
        };
        c.set_sigma(sigma);
        self.comps.push(c);
        self.last_component = Some(self.next_id);
        self.next_id += 1;
        self.min_stored = self.min_weight_stored();
    }

    fn weakest(&self) -> usize {
        first_extreme(self.comps.iter().map(|c| c.w), |v, b| v < b)
    }

    fn remove(&mut self, k: usize) {
        self.comps.swap_remove(k); // the last component takes its place
        self.min_stored = self.min_weight_stored();
    }

    fn decay(&mut self) {
        self.scale *= 1.0 - self.p.beta;
        self.scale_r *= 1.0 - self.p.beta_r;
        if self.scale < RESCALE_BELOW {
            for c in &mut self.comps {
                c.w *= self.scale;
            }
            self.min_stored *= self.scale;
            self.scale = 1.0;
        }
        if self.scale_r < RESCALE_BELOW {
            for c in &mut self.comps {
                c.w_r *= self.scale_r;
            }
            self.scale_r = 1.0;
        }
        while !self.comps.is_empty() && self.min_stored * self.scale < self.p.min_weight {
            self.remove(self.weakest());
        }
    }

    /// The components with their true weights (stored ones times the scales).
    pub fn components(&self) -> impl Iterator<Item = Component> + '_ {
        self.comps.iter().map(|c| Component {
            w: c.w * self.scale,
            w_r: c.w_r * self.scale_r,
            ..*c
        })
    }

    /// The component of greatest spatial weight, None when the map is empty.
    pub fn strongest(&self) -> Option<Component> {
        let k = first_extreme(self.comps.iter().map(|c| c.w), |v, b| v > b);
        self.components().nth(k)
    }

    /// The component of greatest temporal weight, None when the map is empty.
    pub fn most_recent(&self) -> Option<Component> {
        let k = first_extreme(self.comps.iter().map(|c| c.w_r), |v, b| v > b);
        self.components().nth(k)
    }

    /// The greatest spatial weight, 0 when the map is empty.
    pub fn max_weight(&self) -> f64 {
        self.strongest().map_or(0.0, |c| c.w)
    }

    /// sum_k w_k.
    pub fn total_weight(&self) -> f64 {
        self.comps.iter().map(|c| c.w).sum::<f64>() * self.scale
    }

    /// rho at `q`: the weighted isotropic Gaussian mixture's density.
    pub fn density(&self, q: [f64; 3]) -> f64 {
        let norm = norm_const();
        self.components()
            .map(|c| {
                let d2: f64 = (0..3).map(|i| (q[i] - c.mu[i]) * (q[i] - c.mu[i])).sum();
                c.w / (norm * c.sigma.powf(3.0)) * (-0.5 * d2 / (c.sigma * c.sigma)).exp()
            })
            .sum()
    }
}

/// How the gaze focus is found along the line of sight (`GazeFocusParams`, checked there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FocusParams {
    pub angular_tolerance: f64,
    pub fallback_distance: f64,
    pub min_depth: f64,
}

impl Default for FocusParams {
    fn default() -> Self {
        FocusParams {
            angular_tolerance: 15f64.to_radians(),
            fallback_distance: 1.0,
            min_depth: 0.1,
        }
    }
}

/// One gaze focus: the point, the index of the scene point it is on (None: none) and the
/// angle (rad) to it (NaN for none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Focus {
    pub point: [f64; 3],
    pub target: Option<usize>,
    pub angle: f64,
}

/// The gaze focus of a head at `position` looking along `direction` among `targets`: the
/// point of the ray nearest the target it passes closest in angle (within the tolerance,
/// at least `min_depth` ahead), else the point `fallback_distance` along the ray.
pub fn gaze_focus(
    position: [f64; 3],
    direction: [f64; 3],
    targets: &[[f64; 3]],
    p: &FocusParams,
) -> Focus {
    let [px, py, pz] = position;
    let [dx, dy, dz] = direction;
    let norm = (dx * dx + dy * dy + dz * dz).sqrt();
    let u = if norm > 0.0 {
        [dx / norm, dy / norm, dz / norm]
    } else {
        [f64::NAN; 3] // no direction: no point along it either
    };
    let (mut best, mut best_ang, mut best_depth) = (None, f64::INFINITY, 0.0);
    for (k, t) in targets.iter().enumerate() {
        let (rx, ry, rz) = (t[0] - px, t[1] - py, t[2] - pz);
        let depth = rx * u[0] + ry * u[1] + rz * u[2];
        if depth < p.min_depth {
            continue;
        }
        let r = (rx * rx + ry * ry + rz * rz).sqrt();
        if r == 0.0 {
            continue; // the head itself: no direction to it
        }
        let c = depth / r;
        // f64::clamp keeps NaN, as Python's min(max(c, -1), 1) does
        let ang = c.clamp(-1.0, 1.0).acos();
        if ang <= p.angular_tolerance && ang < best_ang {
            (best, best_ang, best_depth) = (Some(k), ang, depth);
        }
    }
    match best {
        Some(k) => Focus {
            point: [
                px + best_depth * u[0],
                py + best_depth * u[1],
                pz + best_depth * u[2],
            ],
            target: Some(k),
            angle: best_ang,
        },
        None => {
            let d = p.fallback_distance;
            Focus {
                point: [px + d * u[0], py + d * u[1], pz + d * u[2]],
                target: None,
                angle: f64::NAN,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dwell(map: &mut GazeMap, g: [f64; 3], steps: usize, t0: f64) -> Vec<Event> {
        (0..steps)
            .map(|i| map.step(Some(g), t0 + 0.05 * i as f64))
            .collect()
    }

    #[test]
    fn a_dwell_becomes_a_component_after_nu_passes() {
        let mut map = GazeMap::new(MapParams::default());
        let events = dwell(&mut map, [1.0, 0.0, 0.5], 8, 0.0);
        assert_eq!(events[0], Event::None);
        assert!(events[1..6].iter().all(|e| *e == Event::Gathering));
        assert_eq!((events[6], events[7]), (Event::Created, Event::Updated));
        assert_eq!(map.len(), 1);
        assert_eq!(map.strongest().map(|c| c.id), Some(0));
        assert_eq!(map.last_component, Some(0));
    }

    #[test]
    fn a_second_place_is_a_second_component_and_the_most_recent() {
        let mut map = GazeMap::new(MapParams::default());
        dwell(&mut map, [1.0, 0.0, 0.5], 10, 0.0);
        dwell(&mut map, [1.0, 0.5, 0.5], 10, 1.0);
        assert_eq!(map.len(), 2);
        assert_eq!(map.most_recent().map(|c| c.id), Some(1));
        assert!((map.total_weight() - map.components().map(|c| c.w).sum::<f64>()).abs() < 1e-12);
        assert!(map.density([1.0, 0.0, 0.5]) > map.density([3.0, 3.0, 3.0]));
    }

    #[test]
    fn weights_decay_until_components_are_dropped() {
        let mut map = GazeMap::new(MapParams::default());
        dwell(&mut map, [1.0, 0.0, 0.5], 8, 0.0);
        for i in 0..2000 {
            map.step(None, 1.0 + 0.05 * i as f64);
        }
        assert!(map.is_empty() && map.max_weight() == 0.0);
    }

    #[test]
    fn the_focus_takes_the_target_nearest_in_angle_or_falls_back() {
        let p = FocusParams::default();
        let targets = [[1.0, 0.05, 0.0], [1.0, -0.2, 0.0], [-1.0, 0.0, 0.0]];
        let f = gaze_focus([0.0; 3], [2.0, 0.0, 0.0], &targets, &p);
        assert_eq!(f.target, Some(0));
        assert!((f.point[0] - 1.0).abs() < 1e-12 && f.point[1] == 0.0);
        let none = gaze_focus([0.0; 3], [0.0, 0.0, 1.0], &targets, &p);
        assert_eq!((none.target, none.point), (None, [0.0, 0.0, 1.0]));
        assert!(none.angle.is_nan());
        let zero = gaze_focus([0.0; 3], [0.0; 3], &targets, &p);
        assert!(zero.target.is_none() && zero.point[0].is_nan());
    }
}
