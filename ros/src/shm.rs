//! The coupling exchange over iceoryx2 shared memory, for a simulator on the same host.
//!
//! - **Lockstep**: a request–response service [`topics::SHM_COUPLING`]; the master sends a
//!   [`CouplingPacket`] request for window `n` and gets one [`CouplingPacket`] response: the
//!   window's body states, mean wrenches and contact counts (status `OK`), or status
//!   `REJECTED` with the reason and nothing changed. The protocol is the DDS one
//!   ([`crate::session`]), so both transports step identically.
//! - **Free**: window results are published on [`topics::SHM_RESULTS`]; commands are read
//!   from [`topics::SHM_COMMANDS`] (a `CouplingPacket` whose window is ignored).
//!
//! Every service lives under the iceoryx2 prefix given by `--shm-prefix`, so concurrent runs
//! (and tests) stay apart. The server polls with `yield_now` while requests keep coming and
//! sleeps 100 µs between polls after 2 ms without one (pure busy-spinning made the p99
//! latency worse on shared cores, `../shared/notes/iceoryx2.md`).

use crate::exchange::{Exchange, Reject, header};
use crate::monitor::StreamMonitor;
use crate::session::{Inputs, Lockstep, Mode, Outcome, RunOptions, Summary};
use demeter_msgs::shm::{
    BeltPacket, BodyPacket, CouplingPacket, MAX_BELTS, MAX_BODIES, SUBSCRIBER_BUFFER, name_bytes,
    name_str,
};
use demeter_msgs::std_types::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3, Wrench};
use demeter_msgs::{BeltSpeed, BodyCoupling, CouplingStep, SimStatus, topics};
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// Error of the shared-memory transport.
#[derive(Debug, thiserror::Error)]
pub enum ShmError {
    /// iceoryx2 refused to create a node, service or port
    #[error("iceoryx2: {0}")]
    Create(String),
    /// the scene does not fit a packet
    #[error("{0}")]
    Layout(String),
    /// the simulation became unstable (it keeps its last good state)
    #[error("simulation stopped: {0}")]
    Unstable(String),
}

fn err(e: impl std::fmt::Debug) -> ShmError {
    ShmError::Create(format!("{e:?}"))
}

fn vec3(a: &[f64]) -> Vector3 {
    Vector3 {
        x: a[0],
        y: a[1],
        z: a[2],
    }
}

/// A request packet as a `CouplingStep` (names must be UTF-8).
pub fn packet_to_step(p: &CouplingPacket) -> Result<CouplingStep, Reject> {
    let bad = |what: &str| Reject::Malformed(format!("{what} is not UTF-8"));
    if p.n_bodies as usize > MAX_BODIES || p.n_belts as usize > MAX_BELTS {
        return Err(Reject::Malformed(format!(
            "{} bodies and {} belts; a packet holds at most {MAX_BODIES} and {MAX_BELTS}",
            p.n_bodies, p.n_belts
        )));
    }
    let mut step = CouplingStep {
        header: header(p.sim_time, "world"),
        seq: p.seq,
        window: p.window,
        ..CouplingStep::default()
    };
    for b in p.bodies.iter().take(p.n_bodies as usize) {
        let name = name_str(&b.name).ok_or_else(|| bad("body name"))?;
        step.bodies.push(BodyCoupling {
            body: name.to_string(),
            pose: Pose {
                position: Point {
                    x: b.pose[0],
                    y: b.pose[1],
                    z: b.pose[2],
                },
                orientation: Quaternion {
                    x: b.pose[3],
                    y: b.pose[4],
                    z: b.pose[5],
                    w: b.pose[6],
                },
            },
            twist: Twist {
                linear: vec3(&b.twist[0..3]),
                angular: vec3(&b.twist[3..6]),
            },
            wrench: Wrench {
                force: vec3(&b.wrench[0..3]),
                torque: vec3(&b.wrench[3..6]),
            },
            contacts: b.contacts,
        });
    }
    for b in p.belts.iter().take(p.n_belts as usize) {
        let name = name_str(&b.name).ok_or_else(|| bad("belt name"))?;
        step.belts.push(BeltSpeed {
            name: name.to_string(),
            speed: b.speed,
        });
    }
    Ok(step)
}

/// A reply as a packet (status and message from the reply). The bodies' names were checked to
/// fit when the bridge started.
pub fn step_to_packet(s: &CouplingStep) -> CouplingPacket {
    let mut p = CouplingPacket {
        seq: s.seq,
        window: s.window,
        sim_time: s.header.stamp.seconds(),
        status: s.status as u32,
        n_bodies: s.bodies.len().min(MAX_BODIES) as u32,
        ..CouplingPacket::default()
    };
    for (o, b) in p.bodies.iter_mut().zip(&s.bodies) {
        let (q, t, w) = (&b.pose, &b.twist, &b.wrench);
        *o = BodyPacket {
            name: name_bytes(&b.body).unwrap_or_default(),
            pose: [
                q.position.x,
                q.position.y,
                q.position.z,
                q.orientation.x,
                q.orientation.y,
                q.orientation.z,
                q.orientation.w,
            ],
            twist: [
                t.linear.x,
                t.linear.y,
                t.linear.z,
                t.angular.x,
                t.angular.y,
                t.angular.z,
            ],
            wrench: [
                w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
            ],
            contacts: b.contacts,
            reserved: 0,
        };
    }
    p.n_belts = s.belts.len().min(MAX_BELTS) as u32;
    for (o, b) in p.belts.iter_mut().zip(&s.belts) {
        *o = BeltPacket {
            name: name_bytes(&b.name).unwrap_or_default(),
            speed: b.speed,
        };
    }
    p.set_message(&s.message);
    p
}

/// The iceoryx2 configuration with `prefix` for every shared-memory file of the run.
pub fn config(prefix: &str) -> Result<iceoryx2::config::Config, ShmError> {
    let mut c = iceoryx2::config::Config::default();
    c.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| {
        ShmError::Create(format!(
            "--shm-prefix \"{prefix}\" is not a valid file-name prefix ({e:?}): use letters, \
             digits, '_', '-' and '.'"
        ))
    })?;
    Ok(c)
}

/// Runs `ex` over shared memory under `prefix` until the options stop it.
pub fn run(ex: Exchange, prefix: &str, opts: &RunOptions) -> Result<Summary, ShmError> {
    if ex.body_names().len() > MAX_BODIES {
        return Err(ShmError::Layout(format!(
            "{} bodies; a packet carries at most {MAX_BODIES}",
            ex.body_names().len()
        )));
    }
    for b in ex.body_names() {
        name_bytes(b).map_err(|e| ShmError::Layout(e.to_string()))?;
    }
    let cfg = config(prefix)?;
    let node = NodeBuilder::new()
        .config(&cfg)
        .create::<ipc::Service>()
        .map_err(err)?;
    let start = Instant::now();
    let (ex, inputs) = match opts.mode {
        Mode::Lockstep => lockstep(&node, ex, opts)?,
        Mode::Free => free(&node, ex, opts)?,
    };
    Ok(Summary {
        windows: ex.window,
        sim_time: ex.sim.time(),
        wall: start.elapsed().as_secs_f64(),
        digest: ex.digest(),
        recorded: 0,
        inputs,
    })
}

/// Polling rhythm: yield while busy, sleep when idle.
struct Idle(Instant);

impl Idle {
    fn pause(&self) {
        if self.0.elapsed() < Duration::from_millis(2) {
            std::thread::yield_now();
        } else {
            std::thread::sleep(Duration::from_micros(100));
        }
    }
}

fn lockstep(
    node: &Node<ipc::Service>,
    ex: Exchange,
    opts: &RunOptions,
) -> Result<(Exchange, Inputs), ShmError> {
    let service = node
        .service_builder(&ServiceName::new(topics::SHM_COUPLING).map_err(err)?)
        .request_response::<CouplingPacket, CouplingPacket>()
        .open_or_create()
        .map_err(err)?;
    let server = service.server_builder().create().map_err(err)?;
    let mut session = Lockstep::new(ex);
    let mut idle = Idle(Instant::now());
    let mut last = Instant::now();
    loop {
        if opts.lockstep_done(&mut session, last) {
            break;
        }
        let Some(active) = server.receive().map_err(err)? else {
            idle.pause();
            continue;
        };
        idle = Idle(Instant::now());
        last = Instant::now();
        let req = *active.payload();
        let response = match packet_to_step(&req) {
            Err(r) => {
                session.inputs.rejected += 1;
                session.inputs.event(SimStatus::ERROR, r.to_string());
                rejected(&req, &r.to_string())
            }
            Ok(step) => match session.handle(&step) {
                Outcome::Stepped(r) | Outcome::Repeated(r) => step_to_packet(&r),
                Outcome::Rejected(r) => rejected(&req, &r.to_string()),
                Outcome::Failed(m) => {
                    let p = rejected(&req, &m);
                    let p = CouplingPacket {
                        status: CouplingPacket::FAILED,
                        ..p
                    };
                    // a master that vanished cannot be told; the node stops either way
                    let _ = active.send_copy(p);
                    return Err(ShmError::Unstable(m));
                }
            },
        };
        if let Err(e) = active.send_copy(response) {
            // the master went away between request and response: keep serving
            session
                .inputs
                .event(SimStatus::WARN, format!("response not delivered: {e:?}"));
        }
    }
    Ok((session.exchange, session.inputs))
}

fn rejected(req: &CouplingPacket, why: &str) -> CouplingPacket {
    let mut p = CouplingPacket {
        seq: req.seq,
        window: req.window,
        sim_time: req.sim_time,
        status: CouplingPacket::REJECTED,
        ..CouplingPacket::default()
    };
    p.set_message(why);
    p
}

fn free(
    node: &Node<ipc::Service>,
    mut ex: Exchange,
    opts: &RunOptions,
) -> Result<(Exchange, Inputs), ShmError> {
    let results = node
        .service_builder(&ServiceName::new(topics::SHM_RESULTS).map_err(err)?)
        .publish_subscribe::<CouplingPacket>()
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .open_or_create()
        .map_err(err)?;
    let publisher = results.publisher_builder().create().map_err(err)?;
    let commands = node
        .service_builder(&ServiceName::new(topics::SHM_COMMANDS).map_err(err)?)
        .publish_subscribe::<CouplingPacket>()
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .open_or_create()
        .map_err(err)?;
    let subscriber = commands
        .subscriber_builder()
        .buffer_size(SUBSCRIBER_BUFFER)
        .create()
        .map_err(err)?;
    let mut inputs = Inputs::default();
    let mut monitor = StreamMonitor::default();
    let t0 = Instant::now();
    let mut seq = 0u64;
    // a rejected command is reported once, in the next result
    let mut refused: Option<String> = None;
    loop {
        if opts.free_done(&ex) {
            break;
        }
        while let Some(sample) = subscriber.receive().map_err(err)? {
            let p = *sample.payload();
            let a = monitor.observe(p.seq, p.sim_time, ex.sim.time(), opts.max_age);
            if !inputs.arrival(topics::SHM_COMMANDS, a) {
                continue;
            }
            match packet_to_step(&p).and_then(|s| ex.apply(&s)) {
                Ok(()) => inputs.received += 1,
                Err(r) => {
                    inputs.rejected += 1;
                    inputs.event(SimStatus::ERROR, r.to_string());
                    refused = Some(r.to_string());
                }
            }
        }
        if let Err(e) = ex.step_window() {
            let m = e.to_string();
            inputs.event(SimStatus::ERROR, m.clone());
            let mut p = step_to_packet(&ex.refusal(ex.window, CouplingStep::FAILED, &m));
            p.seq = seq;
            // subscribers learn why the results stop
            let _ = publisher.send_copy(p);
            return Err(ShmError::Unstable(m));
        }
        let mut reply = ex.reply(seq);
        if let Some(m) = refused.take() {
            reply.status = CouplingStep::REJECTED;
            reply.message = m;
        }
        let p = step_to_packet(&reply);
        seq += 1;
        publisher.send_copy(p).map_err(err)?;
        if opts.realtime {
            let ahead = ex.sim.time() - t0.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(Duration::from_secs_f64(ahead));
            }
        }
    }
    Ok((ex, inputs))
}
