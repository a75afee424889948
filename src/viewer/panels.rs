//! The egui panels: playback and tuning on the left, live readouts on the right (each pad's
//! tactile image, the classifier's raw and filtered output with its threshold, epsilon, the
//! joints), a status line below; the 3D view is the free space between, where the mouse orbits
//! (left drag), pans (right or middle drag) and zooms (wheel). The panels only read the state
//! and return [`Action`]s; nothing here needs a window, so tests run it on a bare context.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use super::params::{KNOBS, Section};
use super::player::Live;
use super::state::{Action, ViewerState};
use crate::assess::TrialReport;
use crate::episode::watch::StepLog;
use crate::episode::{EpisodeResult, Method};
use crate::model::HandModel;
use crate::render::colormap;
use crate::stability::{Filter, FilterSettings};
use crate::tactile::SkinLayout;

/// What the panels show, read from the player and the models each frame.
pub struct Views<'a> {
    /// The hand of the running trial.
    pub hand: &'a HandModel,
    /// Its skin.
    pub layout: &'a SkinLayout,
    /// The latest step.
    pub live: Option<&'a Live>,
    /// Every step of the trial so far.
    pub log: &'a [StepLog],
    /// The trial's result, once it has ended.
    pub finished: Option<&'a TrialReport>,
    /// The episode's result, once it has ended.
    pub episode: Option<&'a EpisodeResult>,
    /// Whether a stability classifier runs.
    pub classifier: bool,
    /// Whether an experience database is open.
    pub database: bool,
    /// Built-in hands to pick from.
    pub hands: &'a [&'a str],
    /// Built-in objects to pick from.
    pub objects: &'a [String],
    /// Frames per second of the window.
    pub fps: f64,
    /// The graphics adapter, in words.
    pub adapter: &'a str,
    /// Why the trial could not run, if it could not.
    pub error: Option<&'a str>,
}

/// The panels' own text fields, kept between frames.
#[derive(Clone, Debug)]
pub struct PanelText {
    /// Where "Save scene" writes and "Open scene" reads.
    pub scene_file: String,
    /// Where "Screenshot" writes.
    pub screenshot_file: String,
}

impl Default for PanelText {
    fn default() -> Self {
        PanelText {
            scene_file: "tuned.toml".into(),
            screenshot_file: "viewer.png".into(),
        }
    }
}

/// The stability plot's series, with the filter the panel chose run over the logged classes:
/// (time, class, filtered) per close sample, and when it declared stable.
pub struct Refiltered {
    /// Close samples: simulated time, raw class, filtered value.
    pub samples: Vec<(f32, bool, f64)>,
    /// Simulated time of the stable verdict, if reached.
    pub decided: Option<f32>,
}

/// Run `filter` over the classes logged during the last close of `log` (the filter is live: a
/// change shows at once on the trial already run).
pub fn refilter(log: &[StepLog], filter: FilterSettings) -> Refiltered {
    // The last close: the classes of a later close restart the estimator, as in a trial.
    let start = log
        .iter()
        .rposition(|s| s.class.is_some())
        .map(|end| log[..=end].iter().rposition(|s| s.class.is_none()).map_or(0, |i| i + 1))
        .unwrap_or(log.len());
    let mut state = crate::stability::filter::FilterState::new(filter);
    let mut samples = Vec::new();
    let mut decided = None;
    for s in log[start..].iter().take_while(|s| s.class.is_some()) {
        let class = s.class.unwrap_or(false);
        let (filtered, stable) = state.update(class);
        if stable && decided.is_none() {
            decided = Some(s.time);
        }
        samples.push((s.time, class, filtered));
    }
    Refiltered { samples, decided }
}

/// Draw every panel; the actions asked for come back, with the free rectangle for the 3D view
/// (in points).
pub fn show(ui: &mut egui::Ui, state: &ViewerState, text: &mut PanelText, views: &Views) -> (Vec<Action>, Rect) {
    let mut actions = Vec::new();
    egui::Panel::bottom("status").show(ui, |ui| status_line(ui, state, views));
    egui::Panel::left("controls").default_size(300.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| controls(ui, state, text, views, &mut actions));
    });
    egui::Panel::right("readouts").default_size(300.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| readouts(ui, state, views));
    });
    let view = egui::CentralPanel::no_frame()
        .show(ui, |ui| {
            let rect = ui.max_rect();
            let response = ui.interact(rect, ui.scope_id().with("3d view"), Sense::drag());
            let d = response.drag_delta();
            if response.dragged_by(egui::PointerButton::Primary) && d != Vec2::ZERO {
                actions.push(Action::Orbit(-d.x * 0.4, d.y * 0.4));
            }
            if (response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle))
                && d != Vec2::ZERO
            {
                let h = rect.height().max(1.0);
                actions.push(Action::Pan(d.x / h, d.y / h));
            }
            if response.hovered() {
                let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                if scroll != 0.0 {
                    actions.push(Action::Zoom(scroll / 50.0));
                }
            }
            rect
        })
        .inner;
    (actions, view)
}

fn status_line(ui: &mut egui::Ui, state: &ViewerState, views: &Views) {
    ui.horizontal(|ui| {
        if let Some(e) = views.error {
            ui.colored_label(Color32::LIGHT_RED, e);
        } else {
            ui.label(&state.status);
        }
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.label(format!("{:.0} fps · {}", views.fps, views.adapter));
        });
    });
}

fn controls(ui: &mut egui::Ui, state: &ViewerState, text: &mut PanelText, views: &Views, actions: &mut Vec<Action>) {
    ui.heading("GraspLab");
    ui.label(format!(
        "{} on {}, trial {} (seed {})",
        state.active.hand.name,
        state
            .active
            .objects
            .get(state.active.target)
            .map_or("?", |o| o.name.as_str()),
        state.trial,
        state.active.seed
    ));
    ui.separator();
    ui.horizontal(|ui| {
        if state.playing {
            if ui.button("Pause").clicked() {
                actions.push(Action::Pause);
            }
        } else if ui.button("Play").clicked() {
            actions.push(Action::Play);
        }
        if ui.button("Step").on_hover_text("one physics step").clicked() {
            actions.push(Action::Step(1));
        }
        if ui
            .button("Reset")
            .on_hover_text("run the trial again with the tuned values")
            .clicked()
        {
            actions.push(Action::Reset);
        }
    });
    let mut speed = state.speed;
    if ui
        .add(
            egui::Slider::new(&mut speed, 0.01..=10.0)
                .logarithmic(true)
                .text("x real time"),
        )
        .changed()
    {
        actions.push(Action::Speed(speed));
    }
    let mut phases = state.phase_by_phase;
    if ui
        .checkbox(&mut phases, "phase by phase")
        .on_hover_text("pause at the start of approach, close, lift and hold")
        .changed()
    {
        actions.push(Action::PhaseByPhase(phases));
    }
    ui.horizontal(|ui| {
        ui.label("trial");
        if ui.button("<").on_hover_text("previous trial").clicked() && state.trial > 0 {
            actions.push(Action::Trial(state.trial - 1));
        }
        let mut t = state.trial;
        if ui.add(egui::DragValue::new(&mut t).range(0..=100_000)).changed() {
            actions.push(Action::Trial(t));
        }
        if ui.button(">").on_hover_text("next trial").clicked() {
            actions.push(Action::Trial(state.trial + 1));
        }
        ui.label(format!("of {}", state.active.trials));
        if ui.button("Frame").on_hover_text("camera back on the grasp").clicked() {
            actions.push(Action::Frame);
        }
    });
    ui.separator();
    pick(
        ui,
        "hand",
        &state.tuned.hand.name,
        views.hands.iter().map(|s| s.to_string()),
        |n| actions.push(Action::Hand(n)),
    );
    let object = state
        .tuned
        .objects
        .get(state.tuned.target)
        .map_or("", |o| o.name.as_str());
    pick(ui, "object", object, views.objects.iter().cloned(), |n| {
        actions.push(Action::Object(n))
    });
    for section in Section::ALL {
        egui::CollapsingHeader::new(section.title())
            .default_open(section == Section::Controller)
            .show(ui, |ui| {
                for knob in KNOBS.iter().filter(|k| k.section == section) {
                    let now = knob.get(&state.tuned, views.hand);
                    let mut v = now;
                    ui.horizontal(|ui| {
                        let mut drag = egui::DragValue::new(&mut v)
                            .speed(knob.speed)
                            .range(knob.range.0..=knob.range.1);
                        if knob.whole() {
                            drag = drag.fixed_decimals(0);
                        }
                        let r = ui.add(drag);
                        ui.label(if knob.unit.is_empty() {
                            knob.label.to_string()
                        } else {
                            format!("{} ({})", knob.label, knob.unit)
                        })
                        .on_hover_text(knob.key);
                        if r.changed() && v != now {
                            actions.push(Action::Set(knob.key.into(), v));
                        }
                    });
                }
                ui.weak("applies at reset");
            });
    }
    egui::CollapsingHeader::new("Stability estimator")
        .default_open(true)
        .show(ui, |ui| {
            if !views.classifier {
                ui.weak("no classifier: start the viewer with --stability MODEL (grasplab stability train)");
            }
            let f = state.filter;
            let mut kind = match f.filter {
                Filter::None => 0,
                Filter::Mean { .. } => 1,
                Filter::Exponential { .. } => 2,
            };
            let mut window = match f.filter {
                Filter::Mean { window } => window,
                _ => 25,
            };
            let mut alpha = match f.filter {
                Filter::Exponential { alpha } => alpha,
                _ => 0.056,
            };
            let mut threshold = f.threshold;
            ui.horizontal(|ui| {
                ui.radio_value(&mut kind, 0, "none");
                ui.radio_value(&mut kind, 1, "mean");
                ui.radio_value(&mut kind, 2, "exponential");
            });
            match kind {
                1 => {
                    ui.add(egui::DragValue::new(&mut window).range(1..=500).prefix("window "));
                }
                2 => {
                    ui.add(
                        egui::DragValue::new(&mut alpha)
                            .speed(0.001)
                            .range(0.001..=1.0)
                            .prefix("alpha "),
                    );
                }
                _ => {}
            }
            ui.add(egui::Slider::new(&mut threshold, 0.0..=1.0).text("threshold"));
            let filter = match kind {
                1 => Filter::Mean { window },
                2 => Filter::Exponential { alpha },
                _ => Filter::None,
            };
            let chosen = FilterSettings { filter, threshold };
            if chosen != f {
                actions.push(Action::Filter(chosen));
            }
            ui.weak("applies live: the plot re-filters the classes already seen");
        });
    egui::CollapsingHeader::new("Episodes and adjustment").show(ui, |ui| {
        let mode = state.tuned_mode;
        let mut method = mode.method;
        ui.radio_value(&mut method, None, "single grasp trials");
        for m in Method::ALL {
            // What each method needs: a verdict (the classifier) and, for experience, a database.
            let ready = (!m.uses_estimator() || views.classifier) && (!m.uses_experience() || views.database);
            ui.add_enabled_ui(ready, |ui| {
                ui.radio_value(&mut method, Some(m), format!("episodes: {}", m.name()));
            });
        }
        if method != mode.method {
            actions.push(Action::Episode(method));
        }
        let mut attempts = mode.attempts;
        if ui
            .add(
                egui::DragValue::new(&mut attempts)
                    .range(0..=20)
                    .prefix("at most ")
                    .suffix(" adjustments"),
            )
            .changed()
        {
            actions.push(Action::Attempts(attempts));
        }
        ui.weak(
            "applies at reset; episodes as `grasplab run --episode --method M --attempts N` runs them \
             (random and experience read the classifier's verdict: --stability; experience asks the \
             database: --db). Algorithm 1's k and ranges are under Adjustment, saved with the scene",
        );
    });
    ui.separator();
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut text.scene_file);
        if ui.button("Save scene").clicked() {
            actions.push(Action::SaveScene(text.scene_file.clone().into()));
        }
        if ui.button("Open").on_hover_text("open this scene file").clicked() {
            actions.push(Action::LoadScene(text.scene_file.clone().into()));
        }
    });
    ui.horizontal(|ui| {
        ui.text_edit_singleline(&mut text.screenshot_file);
        if ui.button("Screenshot").clicked() {
            actions.push(Action::Screenshot(text.screenshot_file.clone().into()));
        }
    });
    // Last, so that the buttons above do not move when it comes and goes.
    if state.pending() {
        ui.colored_label(Color32::YELLOW, "tuned values wait for a reset");
    }
}

fn pick(
    ui: &mut egui::Ui,
    label: &str,
    current: &str,
    options: impl Iterator<Item = String>,
    mut chosen: impl FnMut(String),
) {
    egui::ComboBox::from_label(label)
        .selected_text(current)
        .show_ui(ui, |ui| {
            for name in options {
                if ui.selectable_label(name == current, &name).clicked() && name != current {
                    chosen(name);
                }
            }
        });
}

fn readouts(ui: &mut egui::Ui, state: &ViewerState, views: &Views) {
    match views.live {
        Some(live) => {
            ui.label(format!(
                "{}  t = {:.3} s  step {}",
                live.phase.name(),
                live.time,
                live.step
            ));
        }
        None => {
            ui.label("starting...");
        }
    }
    if let (Some(method), Some(last)) = (state.mode.method, views.log.last()) {
        ui.label(format!(
            "episode ({}), grasp {} of at most {}",
            method.name(),
            last.attempt + 1,
            state.mode.attempts + 1
        ));
    }
    if let Some(e) = views.episode {
        episode_table(ui, e);
    }
    if let Some(r) = views.finished {
        let t = &r.trial;
        ui.strong(format!("ended: {} ({})", t.outcome.name(), t.reason));
        ui.label(format!(
            "closing {:.3} s, grip {:.2} N, rose {:.1} mm",
            t.closing_time,
            t.grip_force,
            t.object_rise * 1000.0
        ));
    }
    ui.separator();
    ui.strong("Grasp quality");
    let quality = views
        .finished
        .and_then(|r| r.quality.as_ref())
        .or_else(|| views.live.and_then(|l| l.quality.as_ref()));
    match quality {
        Some(q) => {
            ui.label(format!(
                "epsilon {:.4}{}",
                q.epsilon,
                if views.finished.is_some() {
                    " (end of close)"
                } else {
                    " (now)"
                }
            ));
            ui.label(format!("{:?}", q.verdict));
        }
        None => {
            ui.weak("no contacts on the object yet");
        }
    }
    ui.separator();
    ui.strong("Stability");
    let series = refilter(views.log, state.filter);
    stability_plot(ui, &series, state.filter.threshold);
    match series.decided {
        Some(t) => ui.label(format!("declared stable at t = {t:.3} s")),
        None if series.samples.is_empty() => ui.weak(if views.classifier {
            "no close samples yet"
        } else {
            "no classifier"
        }),
        None => ui.label("not declared stable"),
    };
    ui.separator();
    ui.strong("Tactile pads");
    if let Some(live) = views.live {
        pads(ui, views.layout, &live.taxels, views.hand.skin.saturation_kpa as f32);
    }
    ui.separator();
    ui.strong("Joints");
    if let Some(live) = views.live {
        egui::Grid::new("joints").striped(true).show(ui, |ui| {
            for (j, q) in views.hand.joints.iter().zip(&live.joints) {
                ui.label(&j.name);
                ui.label(format!("{:7.2}°", q.to_degrees()));
                ui.end_row();
            }
        });
    }
}

/// An episode's grasps: how each close ended, the verdict, epsilon, the lift and the adjustment
/// that followed; then how the episode ended.
fn episode_table(ui: &mut egui::Ui, e: &EpisodeResult) {
    ui.strong(match (e.held_after, &e.failed) {
        (_, Some(why)) => format!("episode failed: {why}"),
        (Some(k), None) => format!("episode: held after {k} adjustments"),
        (None, None) => "episode: never held".to_string(),
    });
    egui::Grid::new("attempts").striped(true).show(ui, |ui| {
        for h in ["#", "close", "verdict", "epsilon", "lift", "adjustment"] {
            ui.strong(h);
        }
        ui.end_row();
        for a in &e.attempts {
            ui.label(a.attempt.to_string());
            ui.label(format!("{} {:.2} s", a.close_ended, a.closing_time));
            ui.label(match a.verdict {
                Some(true) => "stable",
                Some(false) => "unstable",
                None => "-",
            });
            ui.label(format!("{:.3}", a.epsilon));
            ui.label(a.lift.map_or("-".to_string(), |o| o.name().to_string()));
            ui.label(a.adjustment.as_ref().map_or("-".to_string(), |j| {
                if j.identity {
                    "none found".to_string()
                } else {
                    format!("{:.1}° {:.1} mm", j.angle_deg, j.shift_mm)
                }
            }));
            ui.end_row();
        }
    });
}

/// The classifier's raw class (dots) and filtered value (line) over the close, with the
/// threshold (dashed) and the verdict (a vertical line): the paper's Figures 1 and 2, live.
fn stability_plot(ui: &mut egui::Ui, series: &Refiltered, threshold: f64) {
    let (response, painter) = ui.allocate_painter(Vec2::new(ui.available_width().max(120.0), 110.0), Sense::hover());
    let rect = response.rect;
    painter.rect_filled(rect, 2.0, Color32::from_gray(24));
    let Some(&(t0, _, _)) = series.samples.first() else {
        return;
    };
    let t1 = series.samples.last().map_or(t0, |s| s.0).max(t0 + 0.1);
    let at = |t: f32, v: f64| {
        Pos2::new(
            rect.left() + (t - t0) / (t1 - t0) * rect.width(),
            rect.bottom() - 6.0 - v as f32 * (rect.height() - 12.0),
        )
    };
    let thr = at(t0, threshold).y;
    painter.add(egui::Shape::dashed_line(
        &[Pos2::new(rect.left(), thr), Pos2::new(rect.right(), thr)],
        Stroke::new(1.0, Color32::GRAY),
        4.0,
        4.0,
    ));
    for &(t, class, _) in &series.samples {
        painter.circle_filled(at(t, if class { 1.0 } else { 0.0 }), 1.5, Color32::LIGHT_BLUE);
    }
    let line: Vec<Pos2> = series.samples.iter().map(|&(t, _, f)| at(t, f)).collect();
    painter.add(egui::Shape::line(
        line,
        Stroke::new(1.5, Color32::from_rgb(255, 170, 60)),
    ));
    if let Some(t) = series.decided {
        let x = at(t, 0.0).x;
        painter.line_segment(
            [Pos2::new(x, rect.top()), Pos2::new(x, rect.bottom())],
            Stroke::new(1.0, Color32::LIGHT_GREEN),
        );
    }
}

/// Each pad's taxels as a heatmap (viridis, 0 to the skin's saturation).
fn pads(ui: &mut egui::Ui, layout: &SkinLayout, taxels: &[f32], saturation: f32) {
    let peak = taxels.iter().copied().fold(0.0f32, f32::max);
    let top = colormap::pressure_scale(peak, saturation);
    ui.weak(format!("0 to {top:.0} kPa (peak {peak:.0})"));
    ui.horizontal_wrapped(|ui| {
        for pad in &layout.pads {
            ui.vertical(|ui| {
                let cell = (60.0 / pad.rows.max(pad.cols).max(1) as f32).clamp(3.0, 12.0);
                let size = Vec2::new(pad.cols as f32 * cell, pad.rows as f32 * cell);
                let (response, painter) = ui.allocate_painter(size, Sense::hover());
                let origin = response.rect.min;
                for (i, t) in pad.taxels.iter().enumerate() {
                    let v = taxels.get(pad.address + i).copied().unwrap_or(0.0);
                    let c = colormap::viridis((v / top).clamp(0.0, 1.0));
                    let min = origin + Vec2::new(t.col as f32 * cell, t.row as f32 * cell);
                    painter.rect_filled(
                        Rect::from_min_size(min, Vec2::splat(cell - 0.5)),
                        0.0,
                        Color32::from_rgb((c[0] * 255.0) as u8, (c[1] * 255.0) as u8, (c[2] * 255.0) as u8),
                    );
                }
                response.on_hover_text(&pad.name);
                ui.small(&pad.name);
            });
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builtin::resolve_scene;
    use crate::model::scene::Scene;
    use crate::sim::trial::Phase;

    fn log(classes: &[Option<bool>]) -> Vec<StepLog> {
        classes
            .iter()
            .enumerate()
            .map(|(i, c)| StepLog {
                step: i + 1,
                time: i as f32 * 0.01,
                attempt: 0,
                phase: if c.is_some() { Phase::Close } else { Phase::Approach },
                taxels: 0,
                force: 0.0,
                class: *c,
                filtered: None,
                stable: None,
            })
            .collect()
    }

    #[test]
    fn the_live_filter_runs_over_the_last_close_only() {
        let mut classes = vec![None, Some(true), Some(true), None];
        classes.extend([Some(false), Some(true), Some(true), Some(true)]);
        let l = log(&classes);
        let none = refilter(&l, FilterSettings::NONE);
        assert_eq!(none.samples.len(), 4, "the second close");
        assert_eq!(none.decided, Some(l[5].time));
        let mean = refilter(
            &l,
            FilterSettings {
                filter: Filter::Mean { window: 2 },
                threshold: 0.9,
            },
        );
        assert_eq!(mean.decided, Some(l[6].time), "two trues in the window");
        assert!(refilter(&log(&[None, None]), FilterSettings::NONE).samples.is_empty());
    }

    /// Frames of the panels on a bare context: a drag in the free area comes back as an orbit,
    /// the wheel as a zoom.
    #[test]
    fn the_panels_run_without_a_window_and_turn_clicks_into_actions() {
        let scene = Scene::default();
        let (hand, _) = resolve_scene(&scene).unwrap();
        let layout = SkinLayout::new(&hand);
        let state = ViewerState::new(scene, 0, FilterSettings::PAPER_MEAN);
        let objects = vec!["cylinder".to_string()];
        let views = Views {
            hand: &hand,
            layout: &layout,
            live: None,
            log: &[],
            finished: None,
            episode: None,
            classifier: false,
            database: false,
            hands: &["barrett"],
            objects: &objects,
            fps: 0.0,
            adapter: "none",
            error: None,
        };
        let ctx = egui::Context::default();
        let mut text = PanelText::default();
        let screen = Rect::from_min_size(Pos2::ZERO, Vec2::new(1280.0, 800.0));
        let input = |events: Vec<egui::Event>| egui::RawInput {
            screen_rect: Some(screen),
            events,
            ..Default::default()
        };
        ctx.run_ui(input(vec![]), |ui| {
            let (actions, view) = show(ui, &state, &mut text, &views);
            assert!(actions.is_empty(), "{actions:?}");
            assert!(view.width() > 300.0 && view.height() > 300.0, "{view:?}");
        })
        .drop_without_applying_deltas();
        // Drag in the free area: an orbit.
        let mut got = Vec::new();
        let centre = Pos2::new(640.0, 400.0);
        for events in [
            vec![egui::Event::PointerMoved(centre)],
            vec![egui::Event::PointerButton {
                pos: centre,
                button: egui::PointerButton::Primary,
                pressed: true,
                modifiers: Default::default(),
            }],
            vec![egui::Event::PointerMoved(centre + Vec2::new(40.0, 0.0))],
            vec![egui::Event::PointerMoved(centre + Vec2::new(80.0, 0.0))],
        ] {
            ctx.run_ui(input(events), |ui| got.extend(show(ui, &state, &mut text, &views).0))
                .drop_without_applying_deltas();
        }
        assert!(
            got.iter().any(|a| matches!(a, Action::Orbit(az, _) if *az < 0.0)),
            "{got:?}"
        );
        let mut got = Vec::new();
        for events in [
            vec![egui::Event::PointerButton {
                pos: centre,
                button: egui::PointerButton::Primary,
                pressed: false,
                modifiers: Default::default(),
            }],
            vec![egui::Event::MouseWheel {
                unit: egui::MouseWheelUnit::Point,
                delta: Vec2::new(0.0, 60.0),
                phase: egui::TouchPhase::Move,
                source: egui::MouseWheelSource::Wheel,
                modifiers: Default::default(),
            }],
            vec![],
            vec![],
        ] {
            ctx.run_ui(input(events), |ui| got.extend(show(ui, &state, &mut text, &views).0))
                .drop_without_applying_deltas();
        }
        assert!(got.iter().any(|a| matches!(a, Action::Zoom(z) if *z > 0.0)), "{got:?}");
    }
}
