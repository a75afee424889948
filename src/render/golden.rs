//! Golden-image checks: a picture against a checked-in reference PNG, scored with
//! `image-compare`'s root-mean-square similarity (1 - RMS difference, per RGB channel, the worst
//! channel counts; 1.0 is identical). RMS rather than SSIM: SSIM punishes a one-level flicker in
//! flat regions (rasteriser noise) more than a finger moved by a pixel, RMS the other way round. On a mismatch the actual picture and a difference map
//! are written beside the reference. `GRASPLAB_BLESS=1` writes the references instead.

use std::path::{Path, PathBuf};

use image::RgbaImage;

/// The environment variable that makes [`check`] write references instead of comparing.
pub const BLESS_VAR: &str = "GRASPLAB_BLESS";

/// The score (image-compare's RGB root-mean-square similarity: 1.0 identical) of `actual`
/// against `reference`, and the difference map; an error when their sizes differ.
pub fn score(actual: &RgbaImage, reference: &RgbaImage) -> Result<(f64, image::DynamicImage), String> {
    let a = image::DynamicImage::ImageRgba8(actual.clone()).into_rgb8();
    let r = image::DynamicImage::ImageRgba8(reference.clone()).into_rgb8();
    let sim = image_compare::rgb_similarity_structure(&image_compare::Algorithm::RootMeanSquared, &a, &r)
        .map_err(|e| e.to_string())?;
    Ok((sim.score, sim.image.to_color_map()))
}

/// What a check found.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// The reference was written (blessing).
    Blessed(PathBuf),
    /// The picture matched, with this score.
    Matched(f64),
}

/// Compare `actual` with `dir/NAME.png`: passes when the score is at least `min_score`. On a
/// mismatch (or a size change) writes `NAME.actual.png` and `NAME.diff.png` beside it and says
/// where; a missing reference is an error that says how to make it. With `GRASPLAB_BLESS=1` it
/// writes the reference and passes.
pub fn check(name: &str, actual: &RgbaImage, dir: &Path, min_score: f64) -> Result<Verdict, String> {
    let reference = dir.join(format!("{name}.png"));
    if std::env::var(BLESS_VAR).is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
        actual
            .save_with_format(&reference, image::ImageFormat::Png)
            .map_err(|e| format!("cannot write {}: {e}", reference.display()))?;
        return Ok(Verdict::Blessed(reference));
    }
    let expected = image::open(&reference)
        .map_err(|e| {
            format!(
                "cannot read the reference {} ({e}); make it with {BLESS_VAR}=1 (see README, Rendering)",
                reference.display()
            )
        })?
        .into_rgba8();
    let actual_path = dir.join(format!("{name}.actual.png"));
    let diff_path = dir.join(format!("{name}.diff.png"));
    let write_actual = || {
        actual
            .save_with_format(&actual_path, image::ImageFormat::Png)
            .map_err(|e| format!("cannot write {}: {e}", actual_path.display()))
    };
    if expected.dimensions() != actual.dimensions() {
        write_actual()?;
        return Err(format!(
            "{name}: the picture is {:?} but the reference {} is {:?}; actual written to {}",
            actual.dimensions(),
            reference.display(),
            expected.dimensions(),
            actual_path.display()
        ));
    }
    let (s, diff) = score(actual, &expected)?;
    if s >= min_score {
        // A stale failure's files would mislead.
        let _ = std::fs::remove_file(&actual_path);
        let _ = std::fs::remove_file(&diff_path);
        return Ok(Verdict::Matched(s));
    }
    write_actual()?;
    diff.save_with_format(&diff_path, image::ImageFormat::Png)
        .map_err(|e| format!("cannot write {}: {e}", diff_path.display()))?;
    Err(format!(
        "{name}: score {s:.6} is below {min_score} against {}; actual written to {}, difference map to {} \
         (if the change is intended, regenerate with {BLESS_VAR}=1)",
        reference.display(),
        actual_path.display(),
        diff_path.display()
    ))
}
