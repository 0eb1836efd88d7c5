//! The advised scene file (`demeter study advise --write`, feature `cli`): the user's scene text
//! with the advised variant applied, every changed key marked with a comment that says what it
//! was, and a header that says why (the error, the tolerance, the speed-up).
//!
//! The text is edited in place (toml_edit), so the user's comments and layout stay. The values
//! written are those of [`scene_study::apply`] on the scene (floats in their shortest exact
//! form), so the written file builds the very scene the study ran: its run measures the
//! reported error bit for bit. [`advised_scene_text`] checks this by parsing the text back.

use super::Variant;
use super::advise::{AdviceReport, AdviceRow};
use super::{StudyError, scene_study};
use crate::scene::{DtSpec, Scene};
use std::path::Path;
use toml_edit::{DocumentMut, Item, TableLike, Value};

/// A float as TOML in its shortest exact form: plain within 1e-3..1e6, else with an exponent.
fn float(x: f64) -> Value {
    let text = if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        format!("{x:e}")
    } else if x % 1.0 == 0.0 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    };
    text.parse::<Value>().unwrap_or_else(|_| Value::from(x))
}

/// The text of an item's value for a comment (`"absent"` when missing).
fn shown(item: Option<&Item>) -> String {
    item.and_then(Item::as_value)
        .map_or("absent".to_string(), |v| {
            let mut v = v.clone();
            v.decor_mut().clear();
            v.to_string()
        })
}

/// Sets `key` of `table` to `value` and, when the table is not inline (where no comment may
/// go), marks it with `# advised: <note>`. Returns the old value's text.
fn set(table: &mut dyn TableLike, inline: bool, key: &str, mut value: Value, why: &str) -> String {
    let old = shown(table.get(key));
    if !inline {
        value
            .decor_mut()
            .set_suffix(format!("  # advised: was {old}; {why}"));
    }
    table.insert(key, Item::Value(value));
    old
}

/// The table at `key` of the document, created (as a regular table) when absent; with whether
/// it is inline.
fn section<'a>(
    doc: &'a mut DocumentMut,
    key: &str,
) -> Result<(&'a mut dyn TableLike, bool), StudyError> {
    let item = doc
        .as_table_mut()
        .entry(key)
        .or_insert_with(|| Item::Table(toml_edit::Table::new()));
    let inline = item.is_inline_table();
    item.as_table_like_mut()
        .map(|t| (t, inline))
        .ok_or_else(|| StudyError::Invalid(format!("the scene's {key} is not a table")))
}

/// Rewrites every relative `file = "…"` of the document (meshes, CSV tables) to a path that
/// still names the same file from `to_dir`, when the advised file goes to another folder than
/// the scene's.
fn rebase_files(doc: &mut DocumentMut, from_dir: &Path, to_dir: &Path) {
    use toml_edit::visit_mut::{self, VisitMut};
    struct Rebase {
        base: std::path::PathBuf,
    }
    impl VisitMut for Rebase {
        fn visit_table_like_kv_mut(&mut self, key: toml_edit::KeyMut<'_>, node: &mut Item) {
            if key.get() == "file" {
                if let Some(p) = node.as_str().map(Path::new).filter(|p| p.is_relative()) {
                    let joined = self.base.join(p).display().to_string();
                    *node = Item::Value(Value::from(joined));
                }
            }
            visit_mut::visit_table_like_kv_mut(self, key, node);
        }
    }
    let canon = |d: &Path| {
        let d = if d.as_os_str().is_empty() {
            Path::new(".")
        } else {
            d
        };
        std::fs::canonicalize(d).unwrap_or_else(|_| d.to_path_buf())
    };
    let (from, to) = (canon(from_dir), canon(to_dir));
    if from != to {
        Rebase { base: from }.visit_document_mut(doc);
    }
}

/// The advised scene: `source` (the text of the scene the report was made on, read from
/// `report.scene`) with the report's advice applied, to be written to `target` (relative
/// `file` paths are rewritten when `target` is in another folder than the scene).
///
/// Fails when the report has no advice, when the text does not parse, or when the edited text,
/// parsed back, would not build the scene the study ran (a guard: it cannot happen unless a
/// key of the scene is spelt in a way the editor does not see).
pub fn advised_scene_text(
    scene: &Scene,
    source: &str,
    report: &AdviceReport,
    target: &Path,
) -> Result<String, StudyError> {
    let row = report
        .advised()
        .ok_or_else(|| StudyError::Invalid("no variant is under the tolerance".into()))?;
    let v = row
        .variant
        .ok_or_else(|| StudyError::Invalid("the advice is not a variant".into()))?;
    let applied = scene_study::apply(scene, &v)?;
    let mut doc: DocumentMut = source
        .parse()
        .map_err(|e| StudyError::Invalid(format!("{}: {e}", report.scene)))?;
    let mut changes = Vec::new();

    // what the other edits compare against: the scene at the advised coarse-graining factor
    // (its rules scale a linear law's stiffnesses, which the factor written below redoes)
    let base = if v.coarse == 1.0 {
        scene.clone()
    } else {
        scene.coarsened(v.coarse)?
    };
    edit_simulation(&mut doc, &v, &applied, row, report, &mut changes)?;
    edit_contact(&mut doc, &base, &applied, &v, &mut changes)?;
    edit_materials(&mut doc, &base, &applied, &v, &mut changes);
    edit_coarse(&mut doc, scene, &v, &mut changes)?;
    if let Some(dir) = target.parent() {
        let from = scene.path.parent().unwrap_or(Path::new(""));
        rebase_files(&mut doc, from, dir);
    }

    let header = advice_header(report, row, &v, &changes);
    let text = format!("{header}{doc}");
    verify(&applied, &text, target)?;
    Ok(text)
}

/// Sets the advised scheme and step in `[simulation]`, and notes each change in `changes`.
fn edit_simulation(
    doc: &mut DocumentMut,
    v: &Variant,
    applied: &Scene,
    row: &AdviceRow,
    report: &AdviceReport,
    changes: &mut Vec<String>,
) -> Result<(), StudyError> {
    let why_dt = format!("{:.3e} s instead of {:.3e} s", row.dt, report.as_written.dt);
    {
        let (sim, inline) = section(doc, "simulation")?;
        let old = set(
            sim,
            inline,
            "integrator",
            Value::from(v.integrator.name()),
            "the advised scheme",
        );
        changes.push(format!(
            "simulation.integrator = \"{}\" (was {old})",
            v.integrator.name()
        ));
        let old = set(sim, inline, "dt", Value::from("auto"), &why_dt);
        changes.push(format!("simulation.dt = \"auto\" (was {old})"));
        let frac = applied.file.simulation.dt_fraction.unwrap_or(v.dt_fraction);
        let old = set(
            sim,
            inline,
            "dt_fraction",
            float(frac),
            "the fraction of the critical step the advice runs at",
        );
        changes.push(format!(
            "simulation.dt_fraction = {} (was {old})",
            float(frac)
        ));
        if sim.remove("allow_unstable_dt").is_some() {
            changes.push(
                "simulation.allow_unstable_dt removed (the advice runs below the critical step)"
                    .into(),
            );
        }
    }
    Ok(())
}

/// Sets the advised contact law and stiffnesses in `[contact]` when they changed.
fn edit_contact(
    doc: &mut DocumentMut,
    scene: &Scene,
    applied: &Scene,
    v: &Variant,
    changes: &mut Vec<String>,
) -> Result<(), StudyError> {
    let c = &applied.file.contact;
    if c.normal != scene.file.contact.normal
        || c.kn != scene.file.contact.kn
        || c.ks != scene.file.contact.ks
    {
        let (contact, inline) = section(doc, "contact")?;
        if c.normal != scene.file.contact.normal {
            let old = set(
                contact,
                inline,
                "normal",
                Value::from(c.normal.as_str()),
                "linear springs with the Hertz contact time at the impact speed",
            );
            changes.push(format!("contact.normal = \"{}\" (was {old})", c.normal));
        }
        for (key, k) in [("kn", c.kn), ("ks", c.ks)] {
            if let Some(k) = k {
                let why = if c.normal != scene.file.contact.normal {
                    "K_n = m* (π / t_c)², K_s = K_n 2(1−ν)/(2−ν)"
                } else {
                    "softened"
                };
                let why = if v.softening != 1.0 {
                    format!("{why} × {}", v.softening)
                } else {
                    why.to_string()
                };
                let old = set(contact, inline, key, float(k), &why);
                changes.push(format!("contact.{key} = {k:.6e} N/m (was {old})"));
            }
        }
    }
    Ok(())
}

/// Sets `[coarse_graining] factor` for a coarse-grained advice: the scene's own factor times
/// the variant's (the file stays written for the real grains; loading it applies the rules).
fn edit_coarse(
    doc: &mut DocumentMut,
    scene: &Scene,
    v: &Variant,
    changes: &mut Vec<String>,
) -> Result<(), StudyError> {
    if v.coarse == 1.0 {
        return Ok(());
    }
    let base = scene.raw.coarse_graining.as_ref().map_or(1.0, |c| c.factor);
    let k = base * v.coarse;
    let (cg, inline) = section(doc, "coarse_graining")?;
    let old = set(
        cg,
        inline,
        "factor",
        float(k),
        &format!("particles {} times larger than as written", v.coarse),
    );
    changes.push(format!("coarse_graining.factor = {} (was {old})", float(k)));
    Ok(())
}

/// Sets the softened Young's moduli of the materials.
fn edit_materials(
    doc: &mut DocumentMut,
    scene: &Scene,
    applied: &Scene,
    v: &Variant,
    changes: &mut Vec<String>,
) {
    if v.softening != 1.0 {
        let mut n = 0;
        let old_materials = &scene.file.materials;
        let new_materials = &applied.file.materials;
        match doc.get_mut("materials") {
            Some(Item::ArrayOfTables(arr)) => {
                for (i, t) in arr.iter_mut().enumerate() {
                    if let (Some(Some(e)), Some(Some(_))) = (
                        new_materials.get(i).map(|m| m.youngs_modulus),
                        old_materials.get(i).map(|m| m.youngs_modulus),
                    ) {
                        set(
                            t,
                            false,
                            "youngs_modulus",
                            float(e),
                            &format!("softened × {}", v.softening),
                        );
                        n += 1;
                    }
                }
            }
            Some(Item::Value(Value::Array(arr))) => {
                for (i, val) in arr.iter_mut().enumerate() {
                    if let (Some(t), Some(Some(e))) = (
                        val.as_inline_table_mut(),
                        new_materials.get(i).map(|m| m.youngs_modulus),
                    ) {
                        set(t, true, "youngs_modulus", float(e), "");
                        n += 1;
                    }
                }
            }
            _ => {}
        }
        if n > 0 {
            changes.push(format!(
                "youngs_modulus of {n} material(s) × {} (softened)",
                v.softening
            ));
        }
    }
}

/// The comment block at the head of the advised scene: the advice, its evidence, the changes.
fn advice_header(
    report: &AdviceReport,
    row: &AdviceRow,
    v: &Variant,
    changes: &[String],
) -> String {
    let a = &report.as_written;
    let mut header = format!(
        "# Advised by `demeter study advise` on {}, tolerance {} over {} s:\n\
         # {} at {:.3} of the critical step (dt = {:.4e} s), {} law, E × {}{}.\n\
         # Largest relative error against the reference (velocity Verlet at {} of the critical\n\
         # step, moduli as given): {:.6e} (limiting: {}); the scene as written: {:.3e}.\n\
         # Wall time {:.3} s against {:.3} s as written: {:.2}x faster ({:.3e} against {:.3e}\n\
         # particle-steps). Changed (each marked \"advised\" below):\n",
        report.scene,
        report.tol,
        report.duration,
        v.integrator.name(),
        row.dt_over_critical,
        row.dt,
        row.law,
        v.softening,
        if v.coarse == 1.0 {
            String::new()
        } else {
            format!(", coarse-grained × {}", v.coarse)
        },
        scene_study::REFERENCE.dt_fraction,
        row.error,
        row.limiting.as_deref().unwrap_or("-"),
        a.error,
        row.wall_seconds,
        a.wall_seconds,
        row.speed_up,
        row.particle_steps as f64,
        a.particle_steps as f64,
    );
    for c in changes {
        header.push_str(&format!("#   {c}\n"));
    }
    header.push_str(&format!("# softening: {}\n#\n", report.softening.reason));
    header
}

/// Parses `text` back and checks that it selects what `applied` selects.
fn verify(applied: &Scene, text: &str, target: &Path) -> Result<(), StudyError> {
    let back = Scene::from_str(text, &target.display().to_string())?;
    let (a, b) = (&applied.file, &back.file);
    let same_dt = matches!(
        (a.simulation.dt, b.simulation.dt),
        (DtSpec::Auto, DtSpec::Auto)
    );
    let factor = |s: &Scene| s.coarse.as_ref().map(|c| c.factor);
    let same = same_dt
        && factor(applied) == factor(&back)
        && a.simulation.integrator == b.simulation.integrator
        && a.simulation.dt_fraction == b.simulation.dt_fraction
        && a.simulation.allow_unstable_dt == b.simulation.allow_unstable_dt
        && a.contact.normal == b.contact.normal
        && a.contact.kn == b.contact.kn
        && a.contact.ks == b.contact.ks
        && a.materials.len() == b.materials.len()
        && a.materials
            .iter()
            .zip(&b.materials)
            .all(|(x, y)| x.youngs_modulus == y.youngs_modulus);
    if same {
        Ok(())
    } else {
        Err(StudyError::Invalid(
            "the advised scene does not select the advised variant (a key the editor did not see)"
                .into(),
        ))
    }
}
