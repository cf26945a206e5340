//! errand driven by a VDA 5050 master control no one at errand wrote: `vda-5050-lib`'s
//! MasterController (npm, 1.4.0, MIT), stock — no subclass, no shim — in its VDA 5050 2.0 mode,
//! over a real broker (mosquitto on loopback). The script (tests/interop/vda5050_master.js)
//! hears everything through the library's own callbacks: connection and factsheet, an order
//! through three nodes with detect, pick and drop, an order update releasing the horizon,
//! pause and resume, a cancel mid-drive, three refused orders each reported to its
//! `onOrderProcessed`, and two of three `fleet-sim` vehicles dispatched at once.
//!
//! The library is installed by `.ci/run` under `~/.cache/errand/node_modules` (or where
//! `ERRAND_NODE_MODULES` says); without it, or without node, the test fails saying how to get it.

#[path = "support/broker.rs"]
mod broker;
mod support;

use std::io::Write;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use broker::Broker;
use support::root;

/// Where the npm packages are.
fn node_modules() -> PathBuf {
    let dir = std::env::var_os("ERRAND_NODE_MODULES")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(std::env::var_os("HOME").unwrap_or_default())
                .join(".cache/errand/node_modules")
        });
    assert!(
        dir.join("vda-5050-lib/package.json").is_file(),
        "vda-5050-lib is not installed at {}: install it with \
         `npm install --prefix ~/.cache/errand vda-5050-lib@1.4.0` (.ci/run does this when it is \
         missing), or set ERRAND_NODE_MODULES to a node_modules directory that has it",
        dir.display()
    );
    dir
}

/// A child process killed when dropped, its stderr in a file shown when the test fails.
struct Proc {
    child: Child,
    log: PathBuf,
}

impl Proc {
    fn errand(dir: &std::path::Path, name: &str, args: &[&str]) -> Proc {
        let log = dir.join(format!("{name}.log"));
        let child = Command::new(env!("CARGO_BIN_EXE_errand"))
            .arg("--locations")
            .arg(root().join("locations.yaml"))
            .args(args)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).expect("log"))
            .current_dir(dir)
            .spawn()
            .expect("start errand");
        Proc { child, log }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if std::thread::panicking() {
            let said = std::fs::read_to_string(&self.log).unwrap_or_default();
            let _ = writeln!(std::io::stderr(), "{}:\n{said}", self.log.display());
        }
    }
}

#[test]
fn vda_5050_libs_stock_master_controller_drives_errand_in_2_0() {
    let modules = node_modules();
    let node = Command::new("node").arg("--version").output();
    assert!(
        node.is_ok_and(|o| o.status.success()),
        "node is not installed: this test runs vda-5050-lib's MasterController (apt-get install nodejs npm)"
    );
    let broker = Broker::start();
    let dir = tempfile::tempdir().expect("temp dir");
    let url = broker.url();
    let common = [
        "--broker",
        url.as_str(),
        "--speed",
        "40",
        "--vda-version",
        "2.0",
    ];
    let mut args = vec!["vehicle", "--manufacturer", "errand", "--serial", "lib1"];
    args.extend(common);
    let _vehicle = Proc::errand(dir.path(), "vehicle", &args);
    let mut args = vec!["fleet-sim", "--robots", "3"];
    args.extend(common);
    let _fleet = Proc::errand(dir.path(), "fleet-sim", &args);
    let script = root().join("tests/interop/vda5050_master.js");
    let mut master = Command::new("node")
        .arg(&script)
        .arg(&url)
        .env("NODE_PATH", &modules)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start node");
    // The script bounds each step; this bounds the whole.
    let until = Instant::now() + Duration::from_secs(300);
    while master.try_wait().expect("wait").is_none() {
        if Instant::now() > until {
            let _ = master.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = master.wait_with_output().expect("the script's output");
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success() && said.contains("\nDONE"), "{said}");
    for step in [
        "OK connected",
        "OK factsheet",
        "OK detect",
        "OK pick: the load is listed",
        "OK pause",
        "OK resume",
        "OK order update processed, dropped",
        "OK cancel",
        "OK refused bad1: validationError",
        "OK refused bad2: orderError",
        "OK refused bad3: orderError",
        "OK fleet: two vehicles at once",
    ] {
        assert!(said.contains(step), "{step} missing:\n{said}");
    }
    // The cancel reached the library as a cancellation, FINISHED after the order went.
    assert!(
        said.contains("EVENT orderProcessed o3/0 error=none cancel=true active=false"),
        "{said}"
    );
}
