//! The qhull side: 6-D convex hulls through `qhull-enhanced`, with every qhull error returned as a
//! value and every hull's memory given back.
//!
//! Error handling: qhull reports errors with `qh_errexit`, which `longjmp`s to the `setjmp` that
//! `qhull-enhanced` places around each call (`QhError::try_*`, C code in `qhull-sys-enhanced`); the
//! message qhull writes goes to a temporary file that the crate reads back into the error. Outside
//! such a call `qh_errexit` would `exit()` the process, so every fallible qhull function here runs
//! inside a `try_*` (building, `qh_qhull`, `qh_findbestfacet`, `qh_addpoint`, output preparation).
//!
//! Memory: the crate's `Drop` for `Qh` calls `qh_freeqhull` but not `qh_memfreeshort`, so each hull
//! would leak qhull's short-memory pool: about 1.1 MB per 6-contact evaluation, measured (1.7 GB
//! after 1,500). [`Hull`] frees both before the crate's `Drop` runs (a second `qh_freeqhull` on the
//! cleared structure is a no-op); `repeated_evaluations_do_not_leak` in `tests/quality.rs` guards it.

use std::marker::PhantomData;

use qhull_enhanced::{Qh, QhBuilder, QhError, sys};

/// A point of the 6-D wrench space.
pub(crate) type W6 = [f64; 6];

/// How qhull deals with precision.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Precision {
    /// No facet merging at all (qhull's `Q0`): for joggled input in general position, every facet is
    /// a simplex and qhull does the least work. Precision trouble comes back as an error.
    Simplicial,
    /// qhull's own default in 6-D: exact merges (`Qx`) of coplanar and non-convex facets, for input
    /// that is used as it is.
    Merged,
}

/// One facet hyperplane: `normal . x + offset <= 0` inside, `normal` of unit length.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Plane {
    /// Unit outer normal.
    pub normal: W6,
    /// Offset; the origin's distance to the plane is `-offset` when the origin is inside.
    pub offset: f64,
}

/// A qhull hull in 6-D. Points added with [`Hull::add`] are kept by reference (qhull keeps a pointer
/// to their coordinates), hence the lifetime.
pub(crate) struct Hull<'p> {
    qh: Option<Qh<'static>>,
    /// Largest facet id seen so far: facets made later have larger ids.
    max_id: u32,
    _points: PhantomData<&'p [W6]>,
}

/// The first line of qhull's message that carries its code (`QH6154 Qhull precision error: ...`).
pub(crate) fn reason_of(e: &QhError<'_>) -> String {
    let text = e.error_message.clone().unwrap_or_default();
    let line = text
        .lines()
        .map(str::trim)
        .find(|l| l.starts_with("QH"))
        .or_else(|| text.lines().map(str::trim).find(|l| !l.is_empty()));
    match line {
        Some(l) => l.to_string(),
        None => format!("qhull error {:?}", e.kind),
    }
}

impl<'p> Hull<'p> {
    /// The hull of `points` (copied), computed by `qh_qhull`. With `area`, qhull also computes the
    /// volume (`FA`). `Pp` keeps precision warnings out of the message file.
    pub(crate) fn build(points: &[W6], precision: Precision, area: bool) -> Result<Hull<'p>, String> {
        let coords: Vec<f64> = points.iter().flatten().copied().collect();
        let builder = QhBuilder::default()
            .capture_stderr(true)
            .compute(false)
            .qhull_args(["Pp"])
            .map_err(|e| format!("qhull options: {e}"))?
            .no_premerge(precision == Precision::Simplicial)
            .get_area(area);
        let qh = builder.build_managed(6, coords).map_err(|e| reason_of(&e))?;
        let mut hull = Hull {
            qh: Some(qh),
            max_id: 0,
            _points: PhantomData,
        };
        {
            let qh = hull.qh.as_mut().expect("hull present");
            qh.compute().map_err(|e| reason_of(&e))?;
            if area {
                qh.prepare_output().map_err(|e| reason_of(&e))?;
            }
        }
        hull.max_id = hull.qh().facets().map(|f| f.id()).max().unwrap_or(0);
        Ok(hull)
    }

    fn qh(&self) -> &Qh<'static> {
        self.qh.as_ref().expect("hull present")
    }

    /// Every facet's hyperplane.
    pub(crate) fn planes(&self) -> Vec<Plane> {
        self.qh().facets().filter_map(plane_of).collect()
    }

    /// Calls `f` with the hyperplane of each facet made since the last call (or since the build):
    /// qhull appends new facets at the end of its list with increasing ids. Only valid without facet
    /// merging.
    pub(crate) fn for_new_planes(&mut self, mut f: impl FnMut(Plane)) {
        let mut top = self.max_id;
        for facet in self.qh().all_facets_rev() {
            if facet.next().is_none() {
                continue; // the sentinel at the tail
            }
            if facet.id() <= self.max_id {
                break;
            }
            top = top.max(facet.id());
            if let Some(p) = plane_of(facet) {
                f(p);
            }
        }
        self.max_id = top;
    }

    /// Add `point` to the hull if it is outside (qhull's `qh_findbestfacet` then `qh_addpoint`).
    /// Returns whether it was outside.
    pub(crate) fn add(&mut self, point: &'p W6) -> Result<bool, String> {
        let qh = self.qh.as_ref().expect("hull present");
        let ptr = point.as_ptr() as *mut f64;
        let mut dist = 0.0f64;
        let mut outside: u32 = 0;
        // SAFETY: `raw` is this live hull; qhull only reads the point's 6 coordinates, which outlive
        // the hull ('p). Errors longjmp back into `try_*`, which returns them as values.
        unsafe {
            let raw = Qh::raw_ptr(qh);
            let facet = QhError::try_5(
                raw,
                &mut qh.buffers().borrow_mut().err_file,
                sys::qh_findbestfacet,
                (raw, ptr, 0u32, &mut dist as *mut f64, &mut outside as *mut u32),
            )
            .map_err(|e| reason_of(&e))?;
            if outside == 0 || facet.is_null() {
                return Ok(false);
            }
            QhError::try_4(
                raw,
                &mut qh.buffers().borrow_mut().err_file,
                sys::qh_addpoint,
                (raw, ptr, facet, 0u32),
            )
            .map_err(|e| reason_of(&e))?;
        }
        Ok(true)
    }

    /// The hull's volume (only computed when built with `area`).
    pub(crate) fn volume(&self) -> f64 {
        self.qh().totvol()
    }
}

fn plane_of(f: qhull_enhanced::Facet<'_>) -> Option<Plane> {
    let n = f.normal()?;
    if n.len() != 6 {
        return None;
    }
    let mut normal = [0.0; 6];
    normal.copy_from_slice(n);
    let offset = f.offset();
    (normal.iter().all(|x| x.is_finite()) && offset.is_finite()).then_some(Plane { normal, offset })
}

impl Drop for Hull<'_> {
    fn drop(&mut self) {
        if let Some(qh) = self.qh.take() {
            // SAFETY: the hull is live and no qhull call is running; after `qh_freeqhull(!qh_ALL)`
            // and `qh_memfreeshort` every qhull pointer in the structure is null, so the crate's own
            // `qh_freeqhull` in `Drop` finds nothing left to free.
            unsafe {
                let raw = Qh::raw_ptr(&qh);
                sys::qh_freeqhull(raw, 0);
                let (mut curlong, mut totlong) = (0, 0);
                sys::qh_memfreeshort(raw, &mut curlong, &mut totlong);
            }
            drop(qh);
        }
    }
}
