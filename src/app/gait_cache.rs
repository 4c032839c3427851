//! The gait cache: every gait `/optimize_gait` found (feasible, run to its last iteration) kept
//! as a gait file in one directory (`node.gait_cache_dir`), so that the same request is answered
//! at once, and a request near an earlier one can start from that gait (a warm start).
//!
//! A file's name says what made it: `<family>-<settings>-<seed>.yaml`, where `family` is a hash
//! of everything that defines the cost (the robot model as loaded, its stand, the cost settings)
//! and `settings` a hash of the step parameters and the optimiser's settings (all but the seed
//! and the thread count, which do not change the result). The same family, settings and seed
//! give the same gait bit for bit, so a file with them answers such a request; a request with
//! seed 0 (any seed) takes the best of its family and settings. A warm start takes the gait of
//! the same family whose step parameters are nearest (see [`GaitCache::nearest`]).
//!
//! A gait is kept with what the node checked (its whole walk at 1 kHz, its commands at the servo
//! rate) and the code fingerprint of the build that checked it ([`CODE`]); an answer from the
//! cache evaluates the gait's cycle again (it must give the kept cost) and reruns those checks
//! only when they were made by other code or at another servo rate.
//!
//! The hashes are FNV-1a (64 bits) of a text form: stable across runs and builds, which the
//! standard library's hasher does not promise. A file that does not read, or reads as another
//! robot's, is passed over (and named in the answer), never trusted; writes go to a temporary
//! file renamed into place, so a reader never sees half a file.

use super::gait_file::GaitFile;
use super::params::Params;
use crate::gait::{GaitContext, GaitSpec};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The fingerprint of this build's code (sources, lock file, compiler; see `build.rs`). A cached
/// gait whose [`GaitFile::checked`] names it and the node's servo rate passed the node's walk
/// and command checks in a build that computes them bit for bit as this one does, so its answer
/// from the cache does not run them again; any other gait file is checked again.
pub const CODE: &str = env!("RE_GAIT_CODE");

/// How far a cached gait's step parameters may be from a request's for a warm start: the
/// largest relative difference over the step parameters (length, height, period, double-support
/// and apex ratios). 0.5: a gait for 0.04 m steps warm-starts requests from 0.027 to 0.06 m.
pub const WARM_REACH: f64 = 0.5;

/// The directory of cached gaits.
#[derive(Clone, Debug)]
pub struct GaitCache {
    dir: PathBuf,
}

/// A gait found in the cache.
#[derive(Debug)]
pub struct Cached {
    /// Its file.
    pub path: PathBuf,
    /// What it holds.
    pub file: GaitFile,
    /// How far its step parameters are from the request's ([`WARM_REACH`]'s measure; 0 for the
    /// same).
    pub distance: f64,
}

/// What a lookup passed over: files that did not read.
pub type Skipped = Vec<String>;

impl GaitCache {
    /// The cache in `dir` (made when the first gait is stored).
    pub fn new(dir: impl Into<PathBuf>) -> GaitCache {
        GaitCache { dir: dir.into() }
    }

    /// The directory `node.gait_cache_dir` names: `off` for none, empty for the user's cache
    /// directory (`$XDG_CACHE_HOME/re-gait/gaits`, else `$HOME/.cache/re-gait/gaits`; none
    /// when neither is set), else the path itself.
    pub fn configured(setting: &str) -> Option<GaitCache> {
        match setting {
            "off" => None,
            "" => {
                let base = std::env::var_os("XDG_CACHE_HOME")
                    .filter(|v| !v.is_empty())
                    .map(PathBuf::from)
                    .or_else(|| {
                        std::env::var_os("HOME")
                            .filter(|v| !v.is_empty())
                            .map(|h| PathBuf::from(h).join(".cache"))
                    })?;
                Some(GaitCache::new(base.join("re-gait").join("gaits")))
            }
            dir => Some(GaitCache::new(dir)),
        }
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The gait made with exactly `params` (with `seed`; any seed when 0) for `ctx`, if kept:
    /// the lowest cost of those that match. Also the files passed over.
    pub fn exact(
        &self,
        ctx: &GaitContext,
        params: &Params,
        seed: u64,
    ) -> (Option<Cached>, Skipped) {
        let prefix = format!("{}-{}-", family(ctx, params), settings(params));
        let (found, skipped) = self.scan(&prefix, ctx, params);
        let best = found
            .into_iter()
            .filter(|c| seed == 0 || c.file.optimizer.seed == seed)
            .filter(|c| c.file.spec == params.gait)
            .min_by(|a, b| a.file.evaluation.cost.total_cmp(&b.file.evaluation.cost));
        (best, skipped)
    }

    /// The kept gait of `ctx`'s family (same robot, stand and cost settings) whose step
    /// parameters are nearest `params.gait`, within [`WARM_REACH`]; of equally near ones the
    /// lowest cost. Also the files passed over.
    pub fn nearest(&self, ctx: &GaitContext, params: &Params) -> (Option<Cached>, Skipped) {
        let prefix = format!("{}-", family(ctx, params));
        let (found, skipped) = self.scan(&prefix, ctx, params);
        let best = found
            .into_iter()
            .map(|mut c| {
                c.distance = spec_distance(&c.file.spec, &params.gait);
                c
            })
            .filter(|c| c.distance <= WARM_REACH)
            .min_by(|a, b| {
                a.distance
                    .total_cmp(&b.distance)
                    .then(a.file.evaluation.cost.total_cmp(&b.file.evaluation.cost))
            });
        (best, skipped)
    }

    /// Keep `file`, made with `params` for `ctx`; the path written.
    pub fn store(
        &self,
        ctx: &GaitContext,
        params: &Params,
        file: &GaitFile,
    ) -> Result<PathBuf, String> {
        // A warm start's result is not what the same settings and seed give from the initial
        // guess: it is named apart (`w`, and the gait it started from in the hash), so that only
        // `nearest` finds it.
        let set = match &file.started_from {
            None => settings(params),
            Some(from) => format!("w{}", fnv(&format!("{}\n{from}", settings_text(params)))),
        };
        let name = format!("{}-{set}-{}.yaml", family(ctx, params), file.optimizer.seed);
        let path = self.dir.join(name);
        let text = file.to_yaml().map_err(|e| e.to_string())?;
        std::fs::create_dir_all(&self.dir)
            .map_err(|e| format!("cannot make {}: {e}", self.dir.display()))?;
        let tmp = self.dir.join(format!(".{}.tmp", std::process::id()));
        std::fs::write(&tmp, text).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
        std::fs::rename(&tmp, &path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            format!("cannot write {}: {e}", path.display())
        })?;
        Ok(path)
    }

    /// The readable gait files whose names start with `prefix` and that are `ctx`'s robot's with
    /// `params`' cost settings; the others named in the second list.
    fn scan(&self, prefix: &str, ctx: &GaitContext, params: &Params) -> (Vec<Cached>, Skipped) {
        let (mut found, mut skipped) = (Vec::new(), Vec::new());
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return (found, skipped);
        };
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(prefix) && n.ends_with(".yaml"))
            })
            .collect();
        // Directory order is the file system's: sort, so that ties resolve the same way always.
        paths.sort();
        for path in paths {
            let read = std::fs::read_to_string(&path)
                .map_err(|e| e.to_string())
                .and_then(|t| GaitFile::from_yaml(&t).map_err(|e| e.to_string()))
                .and_then(|f| {
                    f.key_poses(ctx).map_err(|e| e.to_string())?;
                    if f.robot != ctx.robot.name() || f.cost != Some(params.cost) {
                        return Err("made for another robot or other cost settings".into());
                    }
                    Ok(f)
                });
            match read {
                Ok(file) => found.push(Cached {
                    path,
                    file,
                    distance: 0.0,
                }),
                Err(e) => skipped.push(format!("{}: {e}", path.display())),
            }
        }
        (found, skipped)
    }
}

/// The largest relative difference between two gaits' step parameters.
pub fn spec_distance(a: &GaitSpec, b: &GaitSpec) -> f64 {
    let rel = |x: f64, y: f64| {
        let scale = x.abs().max(y.abs());
        if scale == 0.0 {
            0.0
        } else {
            (x - y).abs() / scale
        }
    };
    [
        rel(a.step_length_m, b.step_length_m),
        rel(a.step_height_m, b.step_height_m),
        rel(a.step_period_s, b.step_period_s),
        rel(a.double_support_ratio, b.double_support_ratio),
        rel(a.apex_ratio, b.apex_ratio),
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// FNV-1a, 64 bits, as 16 hex digits.
fn fnv(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The hash of what defines the cost: the robot as loaded (links, joints, limits, inertias, in
/// full precision), its stand, and the cost settings.
fn family(ctx: &GaitContext, params: &Params) -> String {
    let mut text = String::new();
    let _ = write!(text, "{:?}\n{:?}\n{:?}", ctx.robot, ctx.stand, params.cost);
    fnv(&text)
}

/// The step parameters and the optimiser settings but the seed and thread count, as text.
fn settings_text(params: &Params) -> String {
    let mut o = params.optimizer;
    o.seed = 0;
    o.threads = 0;
    format!("{:?}\n{:?}", params.gait, o)
}

/// The hash of [`settings_text`].
fn settings(params: &Params) -> String {
    fnv(&settings_text(params))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_is_the_published_function() {
        // The FNV-1a test vectors of its authors' reference: "" and "a".
        assert_eq!(fnv(""), "cbf29ce484222325");
        assert_eq!(fnv("a"), "af63dc4c8601ec8c");
        assert_eq!(fnv("foobar"), "85944171f73967e8");
    }

    #[test]
    fn distance_is_the_largest_relative_step_difference() {
        let a = GaitSpec::default();
        let mut b = a;
        assert_eq!(spec_distance(&a, &b), 0.0);
        b.step_length_m = a.step_length_m * 1.5;
        b.step_height_m = a.step_height_m * 1.1;
        let d = spec_distance(&a, &b);
        assert!((d - 0.5 / 1.5).abs() < 1e-12, "{d}");
    }

    #[test]
    fn the_configured_directory() {
        assert!(GaitCache::configured("off").is_none());
        let c = GaitCache::configured("/some/where").expect("a cache");
        assert_eq!(c.dir(), Path::new("/some/where"));
    }
}
