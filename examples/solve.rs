//! Solve scenario files and print one line each: `cargo run --release --example solve -- FILE...`.
//! With `-o DIR`, also write each result as `DIR/NAME.result.json`; `-v` prints
//! every SCP iteration; `--guess KIND` overrides the initial guess; `--set KEY=VALUE` any solver
//! setting (`--set transcription=backward_euler`).

use boatsqp::sqp::{solve, Scenario};

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut out_dir = None;
    if let Some(i) = args.iter().position(|a| a == "-o") {
        if i + 1 < args.len() {
            out_dir = Some(args.remove(i + 1));
        }
        args.remove(i);
    }
    // --guess KIND overrides the scenario's initial guess (for comparing them)
    let mut guess: Option<boatsqp::sqp::InitialGuess> = None;
    if let Some(i) = args.iter().position(|a| a == "--guess") {
        if i + 1 < args.len() {
            let kind = args.remove(i + 1);
            match serde_json::from_value(serde_json::Value::String(kind.clone())) {
                Ok(g) => guess = Some(g),
                Err(e) => {
                    eprintln!("--guess {kind}: {e}");
                    std::process::exit(2);
                }
            }
        }
        args.remove(i);
    }
    // --set KEY=VALUE sets any solver setting (VALUE as JSON, else as a string)
    let mut sets: Vec<(String, serde_json::Value)> = Vec::new();
    while let Some(i) = args.iter().position(|a| a == "--set") {
        if i + 1 >= args.len() {
            eprintln!("--set needs KEY=VALUE");
            std::process::exit(2);
        }
        let kv = args.remove(i + 1);
        args.remove(i);
        let Some((k, v)) = kv.split_once('=') else {
            eprintln!("--set {kv}: expected KEY=VALUE");
            std::process::exit(2);
        };
        let v =
            serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.to_string()));
        sets.push((k.to_string(), v));
    }
    let verbose = args.iter().any(|a| a == "-v");
    args.retain(|a| a != "-v");
    let mut failed = false;
    for path in &args {
        let mut sc = match Scenario::from_file(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{path}: {e}");
                failed = true;
                continue;
            }
        };
        sc.solver.verbose = verbose;
        if let Some(g) = guess {
            sc.solver.initial_guess = g;
        }
        if !sets.is_empty() {
            let mut v = serde_json::to_value(&sc.solver).expect("settings serialize");
            for (k, val) in &sets {
                v[k.as_str()] = val.clone();
            }
            sc.solver = match serde_json::from_value(v) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("--set: {e}");
                    std::process::exit(2);
                }
            };
        }
        match solve(&sc) {
            Ok(r) => {
                println!(
                    "{:28} {:15} iters {:3}  time {:8.3} s  cost {:10.4}  defect {:9.2e}  clearance {:>9}  {}",
                    r.name,
                    r.status.as_str(),
                    r.iterations,
                    r.solve_time,
                    r.cost,
                    r.max_defect,
                    r.min_clearance.map_or("-".into(), |c| format!("{c:.3}")),
                    r.message
                );
                if let Some(dir) = &out_dir {
                    let _ = std::fs::create_dir_all(dir);
                    let file = format!("{dir}/{}.result.json", r.name);
                    if let Err(e) = std::fs::write(&file, r.to_json()) {
                        eprintln!("{file}: {e}");
                    }
                }
            }
            Err(e) => {
                eprintln!("{path}: {e}");
                failed = true;
            }
        }
    }
    if failed {
        std::process::exit(1);
    }
}
