//! The tactile sensor of one trial: after every step it reads the skin (taxel pressures from
//! the soft-contact model), the image moments of each pad, the activated taxels as contacts in
//! the hand frame, and the aggregate contact of each link.

use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::math::{Pose, Vector};
use serde::Serialize;

use super::layout::SkinLayout;
use super::pressure::{Scratch, pad_pressures};
use super::raycast::FastPart;
use crate::model::HandModel;
use crate::model::profile::SkinParams;
use crate::sim::World;
use crate::sim::trial::{Flow, Phase, StepObserver, StepView};

/// One activated taxel as a contact: where it is and which way it faces, in the hand (palm) frame.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TaxelContact {
    /// Pad index.
    pub pad: usize,
    /// Taxel index within the pad.
    pub taxel: usize,
    /// Taxel centre, palm frame, m.
    pub position: [f32; 3],
    /// Outward normal (pointing into the object), palm frame.
    pub normal: [f32; 3],
    /// Reading, kPa.
    pub pressure: f32,
}

/// The aggregate contact of one hand link on the object, in the lab frame.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LinkContact {
    /// Hand body index.
    pub body: usize,
    /// Force-weighted contact point.
    pub point: [f32; 3],
    /// Force-weighted unit normal into the object.
    pub normal: [f32; 3],
    /// Total normal force, N.
    pub force: f32,
}

/// Everything the skin reads in one step.
#[derive(Clone, Debug, Default)]
pub struct TactileFrame {
    /// Simulated time, s.
    pub time: f32,
    /// Trial phase.
    pub phase: Option<Phase>,
    /// Joint positions.
    pub joints: Vec<f32>,
    /// Every taxel's reading, kPa; pad `p` is `values[address..address + size]`.
    pub values: Vec<f32>,
    /// Raw image moments of each pad: m00, m10, m01, m20, m11, m02 (x: column, y: row, I: kPa).
    pub moments: Vec<[f32; 6]>,
    /// Normal force Rapier applies between each pad and the object, N.
    pub pad_force: Vec<f32>,
    /// Sum of taxel forces (pressure x area) of each pad, N.
    pub taxel_force: Vec<f32>,
    /// Activated taxels.
    pub contacts: Vec<TaxelContact>,
    /// Aggregate contact per touching link.
    pub links: Vec<LinkContact>,
}

/// Raw moments `m_pq = sum x^p y^q I(x, y)` for (p, q) in (0,0), (1,0), (0,1), (2,0), (1,1), (0,2).
pub fn moments(image: &[f32], rows: usize, cols: usize) -> [f32; 6] {
    let mut m = [0.0f32; 6];
    for r in 0..rows {
        for c in 0..cols {
            let i = image[r * cols + c];
            if i == 0.0 {
                continue;
            }
            let (x, y) = (c as f32, r as f32);
            m[0] += i;
            m[1] += x * i;
            m[2] += y * i;
            m[3] += x * x * i;
            m[4] += x * y * i;
            m[5] += y * y * i;
        }
    }
    m
}

/// The skin of one hand in one trial.
pub struct TactileSensor<'a> {
    hand: &'a HandModel,
    layout: &'a SkinLayout,
    params: SkinParams,
    target: usize,
    rng: ChaCha8Rng,
    /// Frames of every step, when kept.
    pub frames: Vec<TactileFrame>,
    keep: bool,
    /// The latest frame.
    pub last: TactileFrame,
    /// Time spent reading the skin.
    pub elapsed: Duration,
    /// End approaches when a palm pad reads pressure (see [`TactileSensor::stop_on_palm_contact`]).
    palm_stop: bool,
    palm_pads: Vec<usize>,
    // Scratch space, reused every step.
    prepared: Vec<FastPart>,
    image: Vec<f32>,
    scratch: Scratch,
    raw: Vec<f32>,
}

impl<'a> TactileSensor<'a> {
    /// A sensor for `hand` watching object `target`; noise is drawn from `seed`.
    pub fn new(hand: &'a HandModel, layout: &'a SkinLayout, target: usize, seed: u64, keep_frames: bool) -> Self {
        let n = layout.pads.len();
        TactileSensor {
            hand,
            layout,
            params: hand.skin.clone(),
            target,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x7AC7_11E5),
            frames: Vec::new(),
            keep: keep_frames,
            last: TactileFrame {
                values: vec![0.0; layout.taxel_count],
                moments: vec![[0.0; 6]; n],
                pad_force: vec![0.0; n],
                taxel_force: vec![0.0; n],
                ..TactileFrame::default()
            },
            elapsed: Duration::ZERO,
            palm_stop: false,
            palm_pads: (0..n).filter(|&p| layout.pads[p].body == hand.palm_body).collect(),
            prepared: Vec::new(),
            image: Vec::new(),
            scratch: Scratch::default(),
            raw: Vec::new(),
        }
    }

    /// Make the sensor end an approach (return [`Flow::Stop`]) at the first step a palm pad
    /// reads pressure, as the stability paper's data collection moves the hand.
    pub fn stop_on_palm_contact(mut self, on: bool) -> Self {
        self.palm_stop = on;
        self
    }

    /// Whether any palm pad reads pressure in the latest frame.
    pub fn palm_touched(&self) -> bool {
        self.palm_pads
            .iter()
            .any(|&p| self.last.taxel_force.get(p).is_some_and(|&f| f > 0.0))
    }

    /// Read the skin from a step.
    pub fn read(&mut self, view: &StepView) {
        let started = Instant::now();
        let world = view.world;
        let frame = &mut self.last;
        frame.time = view.time;
        frame.phase = Some(view.phase);
        frame.joints.clear();
        frame.joints.extend_from_slice(view.joints);
        frame.contacts.clear();
        frame.links.clear();
        let thickness = self.params.thickness as f32;
        let stiffness = self.params.stiffness as f32;

        // Rapier's normal force on each pad: contact points assigned to the nearest pad of
        // their body, when they lie on (or within a foam thickness of) its grid.
        frame.pad_force.iter_mut().for_each(|f| *f = 0.0);
        let pad_poses: Vec<Pose> = self
            .layout
            .pads
            .iter()
            .map(|p| world.body_pose(p.body) * p.x_bp)
            .collect();
        for c in view.contacts {
            if let Some(pi) = self.layout.pressed_pad(c.body, c.point, thickness, |pi| pad_poses[pi]) {
                frame.pad_force[pi] += c.force;
            }
        }

        // Pressures: geometry gives the patch, the pad's force its size.
        // The object's parts are prepared for ray casts once per trial; only their poses change.
        if self.prepared.is_empty() {
            self.prepared = world.object_parts(self.target).map(|(_, s)| FastPart::new(s)).collect();
        }
        let parts: Vec<(Pose, &FastPart)> = world
            .object_parts(self.target)
            .map(|(p, _)| p)
            .zip(self.prepared.iter())
            .collect();
        self.raw.clear();
        self.raw.resize(self.layout.taxel_count, 0.0);
        let (thickness, stiffness, kernel) = (thickness, stiffness, self.params.kernel);
        for (pi, pad) in self.layout.pads.iter().enumerate() {
            let slice = &mut self.raw[pad.address..pad.address + pad.size()];
            let force = frame.pad_force[pi];
            pad_pressures(
                pad,
                &pad_poses[pi],
                &parts,
                force,
                thickness,
                stiffness,
                kernel,
                &mut self.scratch,
                slice,
            );
        }

        // The sensor's own imperfections, then the outputs.
        let p = &self.params;
        let (sat, dead, band, noise) = (
            p.saturation_kpa as f32,
            p.dead_zone_kpa as f32,
            p.hysteresis_kpa as f32,
            p.noise_kpa as f32,
        );
        for (out, &truth) in frame.values.iter_mut().zip(&self.raw) {
            let mut v = truth;
            if noise > 0.0 && v > 0.0 {
                v += noise * gaussian(&mut self.rng);
            }
            v = v.clamp(0.0, sat);
            // Play-operator hysteresis: the reading follows only past the band.
            let y = if band > 0.0 { out.clamp(v - band, v + band) } else { v };
            *out = if y < dead { 0.0 } else { y };
        }
        let x_w_palm = world.body_pose(self.hand.palm_body) * self.hand.x_b_palm;
        for (pi, pad) in self.layout.pads.iter().enumerate() {
            let slice = &frame.values[pad.address..pad.address + pad.size()];
            self.image.clear();
            self.image.resize(pad.rows * pad.cols, 0.0);
            let mut force = 0.0;
            let x_palm_pad = x_w_palm.inverse() * pad_poses[pi];
            let n = x_palm_pad.rotation * Vector::Z;
            for (ti, (t, &v)) in pad.taxels.iter().zip(slice).enumerate() {
                self.image[t.row * pad.cols + t.col] = v;
                force += v * 1000.0 * t.area;
                if v > 0.0 {
                    let c = x_palm_pad.transform_point(t.center);
                    frame.contacts.push(TaxelContact {
                        pad: pi,
                        taxel: ti,
                        position: c.to_array(),
                        normal: n.to_array(),
                        pressure: v,
                    });
                }
            }
            frame.taxel_force[pi] = force;
            frame.moments[pi] = moments(&self.image, pad.rows, pad.cols);
        }

        // Aggregate contact of each link, from the solver's contacts.
        frame
            .links
            .extend(World::link_contacts(view.contacts).iter().map(|l| LinkContact {
                body: l.body,
                point: l.point.to_array(),
                normal: l.normal.to_array(),
                force: l.force,
            }));
        if self.keep {
            self.frames.push(frame.clone());
        }
        self.elapsed += started.elapsed();
    }
}

impl StepObserver for TactileSensor<'_> {
    fn observe(&mut self, view: &StepView) -> Flow {
        self.read(view);
        if self.palm_stop && view.phase == Phase::Approach && self.palm_touched() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// A standard normal sample.
fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    use rand::RngExt;
    rng.sample(rand_distr::StandardNormal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_a_single_cell() {
        // One cell of 2 kPa at column 2, row 1 of a 3 x 4 image.
        let mut img = vec![0.0; 12];
        img[4 + 2] = 2.0;
        let m = moments(&img, 3, 4);
        assert_eq!(m, [2.0, 4.0, 2.0, 8.0, 4.0, 2.0]);
    }
}
