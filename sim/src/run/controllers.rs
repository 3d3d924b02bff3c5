//! Which controller a scenario runs: `[controller] kind` names a registered kind (`cds`, the
//! paper's, by default), and `[controller.<kind>]` holds that kind's own parameters. A
//! [`Registry`] maps kinds to constructors; `cdsim::cli::main_with` takes more registrations,
//! so a user's crate gets every command for its own controller.

use cdsim_controller::controller::Mode;
use cdsim_controller::interface::Controller;
use cdsim_controller::spiral::{SpiralParams, SpiralSearch, SpiralStiffness};

use crate::error::{Error, Result};
use crate::run::closed_loop::Run;
use crate::run::paper::PaperController;
use crate::scenario::loaded::Scenario;

/// A controller of a scenario: its own parameter table (`[controller.<kind>]`, empty when the
/// file has none) is read and checked by the constructor, which names file and field on error.
pub type Build = fn(&Scenario, &toml::Table) -> Result<Box<dyn Controller + Send>>;

/// One registered controller kind.
#[derive(Clone, Copy, Debug)]
pub struct Registration {
    /// The name `[controller] kind` takes.
    pub kind: &'static str,
    /// What it is, in one line (listed with an unknown kind).
    pub about: &'static str,
    pub build: Build,
}

/// The kinds a process knows: the built-in ones and any a binary registered.
#[derive(Clone, Debug)]
pub struct Registry {
    kinds: Vec<Registration>,
}

impl Default for Registry {
    fn default() -> Self {
        Self::builtin()
    }
}

fn paper(scenario: &Scenario, params: &toml::Table) -> Result<Box<dyn Controller + Send>> {
    no_paper_table(scenario, params)?;
    Ok(Box::new(PaperController::new(scenario, None)?))
}

/// A `[controller.cds]` table is refused: the paper's controller's fields live in
/// `[controller]` itself, so `controller.cds.mode` would otherwise be read by nobody.
fn no_paper_table(scenario: &Scenario, params: &toml::Table) -> Result<()> {
    match params.keys().next() {
        None => Ok(()),
        Some(key) => Err(Error::Parse {
            path: scenario.path.clone(),
            message: format!(
                "controller.{}.{key}: the paper's controller takes its parameters in [controller] itself (controller.{key})",
                PaperController::NAME
            ),
        }),
    }
}

/// `kind = "spiral_search"`: [`SpiralSearch`] with `[controller.spiral_search]`'s thresholds,
/// tracking the nominal hole axis of the scenario to `task.depth`.
fn spiral(scenario: &Scenario, params: &toml::Table) -> Result<Box<dyn Controller + Send>> {
    use serde::Deserialize;
    let p = SpiralParams::deserialize(toml::Value::Table(params.clone())).map_err(|e| {
        Error::Parse {
            path: scenario.path.clone(),
            message: format!("controller.spiral_search: {e}"),
        }
    })?;
    let field = |cause| Error::Field {
        path: scenario.path.clone(),
        cause,
    };
    p.check("controller.spiral_search.").map_err(field)?;
    let mode = match p.stiffness {
        SpiralStiffness::Fixed => Mode::Fixed,
        SpiralStiffness::Cds => Mode::CdsCms,
    };
    let paper = PaperController::new(scenario, Some(mode))?;
    let search = SpiralSearch::new(
        paper.cds().clone(),
        p,
        scenario.hole_axis(),
        scenario.spec().task.depth,
        paper.object_position(),
        *paper.k_desired(),
    )
    .map_err(field)?;
    Ok(Box::new(search))
}

impl Registry {
    /// The built-in kinds.
    pub fn builtin() -> Self {
        Self {
            kinds: vec![
                Registration {
                    kind: PaperController::NAME,
                    about: "the paper's CDS/CMS controller (controller.mode: cds_cms, cms_only, fixed)",
                    build: paper,
                },
                Registration {
                    kind: "spiral_search",
                    about: "approach pushing, an Archimedean spiral search on a stall, insert on the drop",
                    build: spiral,
                },
            ],
        }
    }

    /// The built-in kinds and `extra` (a kind registered twice is refused).
    pub fn with(extra: &[Registration]) -> Result<Self> {
        let mut r = Self::builtin();
        for reg in extra {
            if r.find(reg.kind).is_some() {
                return Err(Error::Request {
                    path: "<registry>".into(),
                    message: format!("controller kind `{}` is registered twice", reg.kind),
                });
            }
            r.kinds.push(*reg);
        }
        Ok(r)
    }

    fn find(&self, kind: &str) -> Option<&Registration> {
        self.kinds.iter().find(|r| r.kind == kind)
    }

    /// The registered kinds, in order.
    pub fn kinds(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|r| r.kind).collect()
    }

    /// Refuses a scenario whose `controller.kind`, or a `[controller.<kind>]` table, names no
    /// registered kind, listing the registered ones.
    pub fn check(&self, scenario: &Scenario) -> Result<()> {
        let spec = &scenario.spec().controller;
        let listed = || {
            self.kinds
                .iter()
                .map(|r| format!("`{}` ({})", r.kind, r.about))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let unknown = |field: String, kind: &str| Error::Parse {
            path: scenario.path.clone(),
            message: format!(
                "{field}: no controller kind `{kind}` is registered; the registered kinds: {}",
                listed()
            ),
        };
        if self.find(&spec.kind).is_none() {
            return Err(unknown("controller.kind".into(), &spec.kind));
        }
        for kind in spec.params.keys() {
            if self.find(kind).is_none() {
                return Err(unknown(format!("controller.{kind}"), kind));
            }
        }
        Ok(())
    }

    /// The scenario at `path`, refused as `cdsim run` refuses it before its first tick, so that
    /// every command (inspect, report, bless, check, compare, a sweep's cases, …) refuses the
    /// same file the same way before it starts: the file and its URDF ([`Scenario::load`]), and
    /// [`Registry::admit`].
    pub fn load(&self, path: impl AsRef<std::path::Path>) -> Result<Scenario> {
        let s = Scenario::load(path)?;
        self.admit(&s)?;
        Ok(s)
    }

    /// What a run checks of a loaded scenario before its first tick: the start the paper's
    /// controller plans from ([`Run::new`]: K_des, the start configuration) and the controller
    /// kind with its own table, built once and let go.
    pub fn admit(&self, scenario: &Scenario) -> Result<()> {
        Run::new(scenario, None)?;
        self.build(scenario, None).map(drop)
    }

    /// The controller `scenario` names, built from its parameter table; `mode` overrides the
    /// paper's controller's mode (and is refused for another kind).
    pub fn build(
        &self,
        scenario: &Scenario,
        mode: Option<Mode>,
    ) -> Result<Box<dyn Controller + Send>> {
        self.check(scenario)?;
        let spec = &scenario.spec().controller;
        if spec.kind == PaperController::NAME {
            let empty = toml::Table::new();
            no_paper_table(scenario, spec.params.get(&spec.kind).unwrap_or(&empty))?;
            return Ok(Box::new(PaperController::new(scenario, mode)?));
        }
        if mode.is_some() {
            return Err(Error::Request {
                path: scenario.path.clone(),
                message: format!(
                    "--mode is the paper's controller's; this scenario runs controller.kind = `{}`",
                    spec.kind
                ),
            });
        }
        let empty = toml::Table::new();
        let params = spec.params.get(&spec.kind).unwrap_or(&empty);
        let reg = self.find(&spec.kind).expect("checked above");
        (reg.build)(scenario, params)
    }
}
