//! `grasplab bench calibrate`: the pose-uncertainty protocol's sigma, from method (a) alone.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use serde::Serialize;

use super::{EpisodesArgs, bench_objects, protocol_of};
use crate::bench::calibrate::{CALIBRATION_SIGMAS, CALIBRATION_TARGET, CalibrationPoint, calibrate, pick};
use crate::bench::episodes::{Bench, BenchSettings};
use crate::bench::protocol::{DEFAULT_SIGMA_XY, ProtocolName};
use crate::episode::Method;
use crate::files::{csv_record, write_file};
use crate::job::cache::{planned_grasps, progress_bar};
use crate::model::builtin::builtin_hand;
use crate::report::print_stdout;
use crate::tactile::SkinLayout;

#[derive(Serialize)]
struct CalibrationReport<'a> {
    method: &'static str,
    target: f64,
    points: &'a [CalibrationPoint],
    picked: Option<&'a CalibrationPoint>,
    default_sigma_xy: f32,
    settings: &'a BenchSettings,
    elapsed: f64,
}

/// Run the sweep, print the table (or JSON), write calibration.csv, calibration.json and
/// calibration.png into `--out`.
pub fn bench_calibrate(a: EpisodesArgs) -> Result<()> {
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads)
        .build()
        .context("cannot start worker threads")?;
    let mut protocol = protocol_of(&a)?;
    protocol.name = ProtocolName::PoseUncertainty;
    let mut settings = BenchSettings {
        episodes_per_object: a.episodes.unwrap_or(a.scale.episodes()),
        methods: vec![Method::None],
        seed: a.seed,
        protocol,
        ..BenchSettings::default()
    };
    settings.episode.attempts = 0;
    if let Some(mu) = a.hand_friction {
        settings.hand_friction = mu;
    }
    if !a.objects.is_empty() {
        settings.objects = a.objects.clone();
    }
    let objects = bench_objects(&settings.objects)?;
    let hand = builtin_hand("barrett")?;
    if !a.quiet {
        eprintln!(
            "calibrating the pose-uncertainty protocol on method (a) alone: {} objects, {} episodes per object at each of {} sigmas, {} threads",
            objects.len(),
            settings.episodes_per_object,
            CALIBRATION_SIGMAS.len(),
            pool.current_num_threads()
        );
    }
    let p = &settings.protocol;
    let planned = pool.install(|| planned_grasps(&hand, &objects, p.planned_grasps, p.plan_samples, a.quiet))?;
    let mut bench = Bench {
        hand: &hand,
        skin: SkinLayout::new(&hand),
        objects,
        planned,
        model: None,
        adjuster: None,
        settings: settings.clone(),
    };
    let bar = progress_bar(a.quiet, "calibration episodes");
    bar.set_length((CALIBRATION_SIGMAS.len() * settings.objects.len() * settings.episodes_per_object) as u64);
    let done = AtomicUsize::new(0);
    let tick = || bar.set_position(done.fetch_add(1, Ordering::Relaxed) as u64 + 1);
    let points = pool.install(|| calibrate(&mut bench, &CALIBRATION_SIGMAS, &tick));
    bar.finish_and_clear();
    let picked = pick(&points).map(|i| &points[i]);
    let report = CalibrationReport {
        method: Method::None.name(),
        target: CALIBRATION_TARGET,
        points: &points,
        picked,
        default_sigma_xy: DEFAULT_SIGMA_XY,
        settings: &settings,
        elapsed: started.elapsed().as_secs_f64(),
    };
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut csv = String::from("sigma_xy_m,sigma_yaw_rad,object,success,episodes\n");
        for p in &points {
            for (o, s, n) in &p.per_object {
                csv += &csv_record(&[
                    p.sigma_xy.to_string(),
                    p.sigma_yaw.to_string(),
                    o.clone(),
                    s.to_string(),
                    n.to_string(),
                ]);
            }
            csv += &csv_record(&[
                p.sigma_xy.to_string(),
                p.sigma_yaw.to_string(),
                "mean".into(),
                p.mean.to_string(),
                String::new(),
            ]);
        }
        write_file(&dir.join("calibration.csv"), csv.as_bytes())?;
        write_file(
            &dir.join("calibration.json"),
            (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
        )?;
        let xs: Vec<f64> = points.iter().map(|p| p.sigma_xy as f64 * 100.0).collect();
        let mut series = vec![("mean".to_string(), points.iter().map(|p| p.mean).collect::<Vec<_>>())];
        for (k, o) in settings.objects.iter().enumerate() {
            series.push((o.clone(), points.iter().map(|p| p.per_object[k].1).collect()));
        }
        crate::plot::share_against(
            &dir.join("calibration.png"),
            "Method (a), no adjustment: success against the pose error",
            "sigma_xy, cm (sigma_yaw 5 degrees per cm)",
            &xs,
            &series,
            Some(CALIBRATION_TARGET),
        )?;
    }
    if a.json {
        print_stdout(&(serde_json::to_string_pretty(&report)? + "\n"));
        return Ok(());
    }
    let mut out = String::from("method (a) success (held after the transport) against the pose error\n");
    out += &format!("  {:>9} {:>8}", "sigma cm", "yaw deg");
    for o in &settings.objects {
        out += &format!(" {o:>10}");
    }
    out += &format!(" {:>6} {:>15}\n", "mean", "pooled 95% CI");
    for p in &points {
        out += &format!("  {:>9.1} {:>8.1}", p.sigma_xy * 100.0, p.sigma_yaw.to_degrees());
        for (_, s, _) in &p.per_object {
            out += &format!(" {:>9.0}%", s * 100.0);
        }
        out += &format!(
            " {:>5.1}% {:>6.1}-{:.1}%\n",
            p.mean * 100.0,
            p.pooled_interval[0] * 100.0,
            p.pooled_interval[1] * 100.0
        );
    }
    match picked {
        Some(p) => {
            out += &format!(
                "closest to {:.0} %: sigma_xy = {:.1} cm (mean {:.1} %); the built-in default is {:.1} cm",
                CALIBRATION_TARGET * 100.0,
                p.sigma_xy * 100.0,
                p.mean * 100.0,
                DEFAULT_SIGMA_XY * 100.0
            );
            if (p.sigma_xy - DEFAULT_SIGMA_XY).abs() > 1e-6 {
                out += " (this run's settings differ from the ones it was calibrated with, or the physics changed)";
            }
            out += "\n";
        }
        None => out += "no sigma calibrated\n",
    }
    out += &format!("wall time {:.0} s\n", report.elapsed);
    print_stdout(&out);
    Ok(())
}
