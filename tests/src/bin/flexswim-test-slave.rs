//! TEST DOUBLE slave executable: serves `coordinator::testing::{TestFluid, TestSolid}` (not
//! physics) over the real iceoryx2 protocol, as the coordinator launches a slave.
//!
//! `flexswim-test-slave --role fluid|solid [--step-delay-ms N] [--protocol-version V]
//! [--substeps N] [--tag WORD]` — the delay slows each step so fault tests can signal it
//! mid-run; `--protocol-version` and `--substeps` make it misbehave on purpose; `--tag` is
//! ignored (it lets tests find the process with `pgrep -f`). When the coordinator gives it an
//! output directory (`FLEXSWIM_OUTPUT_DIR`), it writes `<role>.txt` there, so tests can check
//! that slave outputs are published with the results.

use coordinator::testing::{TestFluid, TestSolid};
use shared::protocol::server::{serve, ServeOptions};
use shared::slave::{Role, Slave};
use std::time::Duration;

fn main() {
    let mut role = None;
    let mut delay = Duration::ZERO;
    let mut version = None;
    let mut substeps = None;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || {
            args.next()
                .unwrap_or_else(|| fail(&format!("{a} needs a value")))
        };
        match a.as_str() {
            "--role" => role = Some(value().parse::<Role>().unwrap_or_else(|e| fail(&e))),
            "--step-delay-ms" => delay = Duration::from_millis(number(&value())),
            "--protocol-version" => version = Some(number(&value()) as u32),
            "--substeps" => substeps = Some(number(&value()) as u32),
            "--tag" => {
                value();
            }
            other => fail(&format!("unknown argument {other}")),
        }
    }
    let role = role.unwrap_or_else(|| fail("--role fluid|solid is required"));
    let mut options = ServeOptions::from_env(role).unwrap_or_else(|e| fail(&e.to_string()));
    if let Some(v) = version {
        options.protocol_version = v;
    }
    if let Ok(dir) = std::env::var(shared::protocol::ENV_OUTPUT_DIR) {
        let file = std::path::Path::new(&dir).join(format!("{role}.txt"));
        if let Err(e) = std::fs::write(&file, "written by the test-double slave\n") {
            fail(&format!("{}: {e}", file.display()));
        }
    }
    let result = match role {
        Role::Fluid => serve(&options, |spec| {
            Ok(Box::new(TestFluid::new(spec, delay)) as Box<dyn Slave>)
        }),
        Role::Solid => serve(&options, |spec| {
            Ok(Box::new(TestSolid::new(spec, substeps, delay)?) as Box<dyn Slave>)
        }),
    };
    if let Err(e) = result {
        fail(&e.to_string());
    }
}

fn number(s: &str) -> u64 {
    s.parse()
        .unwrap_or_else(|_| fail(&format!("expected a number, got {s:?}")))
}

fn fail(msg: &str) -> ! {
    eprintln!("flexswim-test-slave: {msg}");
    std::process::exit(shared::exit::Exit::BadInput.code());
}
