//! A scene fuzzer: every shipped scene mutated one value at a time (the key deleted, NaN, a
//! negative or a huge number, a wrong type, a missing or endless file, an absurd count) and
//! put through `check` (build) and a short run. Nothing may panic or hang, and every refusal
//! is one line naming the file and, for a bad value, the key.

use demeter::scene::{Scene, SceneError};
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Longest a single case may take before it counts as a hang [s] (a build of the largest
/// shipped scene takes well under a second in the test profile).
const HANG: Duration = Duration::from_secs(60);

/// Steps of the short run after a successful build.
const STEPS: u64 = 3;

fn shipped_scenes() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut out: Vec<PathBuf> = ["scenes", "tests/fmu"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root.join(d)).expect("scene folder"))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    out.sort();
    out
}

/// Paths to every leaf value of `v` (table keys and array indices).
fn leaves(v: &toml::Value, at: &mut Vec<PathPart>, out: &mut Vec<Vec<PathPart>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                at.push(PathPart::Key(k.clone()));
                leaves(x, at, out);
                at.pop();
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                at.push(PathPart::Index(i));
                leaves(x, at, out);
                at.pop();
            }
        }
        _ => out.push(at.clone()),
    }
}

#[derive(Clone, Debug)]
enum PathPart {
    Key(String),
    Index(usize),
}

fn get_mut<'a>(v: &'a mut toml::Value, path: &[PathPart]) -> Option<&'a mut toml::Value> {
    let mut cur = v;
    for p in path {
        cur = match (p, cur) {
            (PathPart::Key(k), toml::Value::Table(t)) => t.get_mut(k)?,
            (PathPart::Index(i), toml::Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

fn delete(v: &mut toml::Value, path: &[PathPart]) {
    let Some((last, parent)) = path.split_last() else {
        return;
    };
    if let (Some(toml::Value::Table(t)), PathPart::Key(k)) = (get_mut(v, parent), last) {
        t.remove(k);
    }
}

/// The mutations of one leaf value (None: delete the key).
fn mutations(leaf: &toml::Value, key: &str, zero: &Path) -> Vec<Option<toml::Value>> {
    use toml::Value as V;
    let mut m = vec![None];
    match leaf {
        V::Float(x) => {
            m.extend(
                [
                    V::Float(f64::NAN),
                    V::Float(-x.abs() - 1.0),
                    V::Float(1e300),
                ]
                .map(Some),
            );
            m.push(Some(V::String("x".into())));
        }
        V::Integer(i) => {
            m.extend(
                [
                    V::Integer(-i.abs() - 1),
                    V::Integer(i64::MAX),
                    V::Integer(1_000_000_000_000),
                ]
                .map(Some),
            );
            m.push(Some(V::Float(f64::NAN)));
        }
        V::String(s) => {
            m.push(Some(V::Integer(1)));
            m.push(Some(V::String(String::new())));
            let is_file = key == "file"
                || key.ends_with("_file")
                || s.ends_with(".csv")
                || s.ends_with(".stl");
            if is_file {
                m.push(Some(V::String("missing-file.csv".into())));
                let ext = Path::new(s)
                    .extension()
                    .map_or("csv".into(), |e| e.to_string_lossy().into_owned());
                m.push(Some(V::String(
                    zero.with_extension(ext).display().to_string(),
                )));
            }
        }
        V::Boolean(b) => m.push(Some(V::String(b.to_string()))),
        V::Array(a) => {
            m.push(Some(V::Array(Vec::new())));
            if let Some(V::Float(_)) = a.first() {
                let mut nan = a.clone();
                nan[0] = V::Float(f64::NAN);
                m.push(Some(V::Array(nan)));
                let mut huge = a.clone();
                huge[0] = V::Float(1e300);
                m.push(Some(V::Array(huge)));
            }
            if let Some(V::Integer(_)) = a.first() {
                m.push(Some(V::Array(
                    a.iter().map(|_| V::Integer(1_000_000_000)).collect(),
                )));
            }
        }
        _ => {}
    }
    m
}

/// What one case gave.
enum Outcome {
    /// refused with this message
    Refused(String, Option<String>),
    /// built and ran (or was stopped by the guard)
    Ran,
    /// a panic, with its message
    Panicked(String),
}

fn run_case(text: String, name: String) -> Outcome {
    let r = std::panic::catch_unwind(move || -> Result<(), SceneError> {
        let scene = Scene::from_str(&text, &name)?;
        let mut sim = scene.build()?;
        let _ = sim.run_steps(STEPS);
        Ok(())
    });
    match r {
        Ok(Ok(())) => Outcome::Ran,
        Ok(Err(e)) => {
            let key = match &e {
                SceneError::Invalid { key, .. } | SceneError::Parse { key, .. } => {
                    Some(key.clone())
                }
                _ => None,
            };
            Outcome::Refused(e.to_string(), key)
        }
        Err(p) => Outcome::Panicked(
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default(),
        ),
    }
}

/// One mutated scene: its text, the scene's file name, and what was changed.
struct Case {
    text: String,
    name: String,
    what: String,
}

/// Caps every particle `count` of `doc` at 500 (per axis for lattices): the fuzzer is after
/// the handling of each key, not the size of the bed, and smaller beds build faster.
fn shrink(v: &mut toml::Value) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t.iter_mut() {
                match x {
                    toml::Value::Integer(i) if k == "count" => *i = (*i).min(500),
                    toml::Value::Array(a) if k == "count" => {
                        for c in a.iter_mut() {
                            if let toml::Value::Integer(i) = c {
                                *i = (*i).min(8);
                            }
                        }
                    }
                    _ => shrink(x),
                }
            }
        }
        toml::Value::Array(a) => a.iter_mut().for_each(shrink),
        _ => {}
    }
}

/// Every mutation of every leaf of every shipped scene.
fn cases(zero: &Path) -> Vec<Case> {
    let mut out = Vec::new();
    for path in shipped_scenes() {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut doc: toml::Value = toml::from_str(&text).unwrap();
        shrink(&mut doc);
        let mut paths = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut paths);
        let name = path.display().to_string();
        for leaf_path in &paths {
            let mut probe = doc.clone();
            let Some(leaf) = get_mut(&mut probe, leaf_path).cloned() else {
                continue;
            };
            let key = match leaf_path.last() {
                Some(PathPart::Key(k)) => k.clone(),
                _ => String::new(),
            };
            for m in mutations(&leaf, &key, zero) {
                let mut v = doc.clone();
                let what = match &m {
                    None => {
                        delete(&mut v, leaf_path);
                        format!("{leaf_path:?} deleted")
                    }
                    Some(x) => {
                        if let Some(slot) = get_mut(&mut v, leaf_path) {
                            *slot = x.clone();
                        }
                        let shown: String = x.to_string().chars().take(60).collect();
                        format!("{leaf_path:?} = {shown}")
                    }
                };
                if let Ok(text) = toml::to_string(&v) {
                    out.push(Case {
                        text,
                        name: name.clone(),
                        what: format!("{name}: {what}"),
                    });
                }
            }
        }
    }
    out
}

#[test]
fn mutated_shipped_scenes_never_panic_or_hang_and_every_refusal_names_file_and_key() {
    let dir = std::env::temp_dir().join(format!("demeter-fuzz-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let zero = dir.join("endless");
    for ext in ["csv", "stl", "obj"] {
        std::os::unix::fs::symlink("/dev/zero", zero.with_extension(ext)).unwrap();
    }
    let all = std::sync::Arc::new(cases(&zero));
    // the panics the cases catch are counted below, not printed
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    // two workers take the cases in turn; each publishes the case it is on and since when,
    // so that a hang is seen and named
    const WORKERS: usize = 2;
    let next = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let busy = std::sync::Arc::new(std::sync::Mutex::new(vec![
        None::<(usize, Instant)>;
        WORKERS
    ]));
    let (tx, rx) = mpsc::channel::<(usize, Outcome, Duration)>();
    for w in 0..WORKERS {
        let (all, next, busy, tx) = (all.clone(), next.clone(), busy.clone(), tx.clone());
        std::thread::spawn(move || {
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(c) = all.get(i) else { break };
                let t0 = Instant::now();
                if let Ok(mut b) = busy.lock() {
                    b[w] = Some((i, t0));
                }
                let o = run_case(c.text.clone(), c.name.clone());
                if tx.send((i, o, t0.elapsed())).is_err() {
                    break;
                }
            }
        });
    }
    drop(tx);
    let (mut refused, mut ran) = (0usize, 0usize);
    let mut failures: Vec<String> = Vec::new();
    let mut slowest = (Duration::ZERO, 0usize);
    let mut answered = 0usize;
    while answered < all.len() {
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok((i, outcome, took)) => {
                answered += 1;
                if took > slowest.0 {
                    slowest = (took, i);
                }
                let c = &all[i];
                match outcome {
                    Outcome::Ran => ran += 1,
                    Outcome::Refused(msg, key) => {
                        refused += 1;
                        let one_line = !msg.contains('\n');
                        let names_file = msg.starts_with(&c.name);
                        let names_key = key
                            .as_deref()
                            .is_none_or(|k| !k.is_empty() && msg.contains(k));
                        if !(one_line && names_file && names_key) {
                            failures.push(format!("{}: message {msg:?}", c.what));
                        }
                    }
                    Outcome::Panicked(p) => failures.push(format!("{}: PANIC {p}", c.what)),
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                let hung = busy.lock().ok().and_then(|b| {
                    b.iter()
                        .flatten()
                        .find(|(_, t)| t.elapsed() > HANG)
                        .map(|(i, _)| *i)
                });
                if let Some(i) = hung {
                    std::panic::set_hook(hook);
                    panic!("{}: no answer after {HANG:?} (a hang)", all[i].what);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "{} mutated scenes: {refused} refused with a message, {ran} built and ran {STEPS} steps, {} failures; slowest case {:?} ({})",
        all.len(),
        failures.len(),
        slowest.0,
        all.get(slowest.1).map_or("", |c| c.what.as_str())
    );
    assert_eq!(answered, all.len(), "a worker stopped early");
    assert!(all.len() > 500, "only {} cases", all.len());
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
