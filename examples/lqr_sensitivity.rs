//! The LQR gain and its exact derivatives with respect to the design's parameters, from the
//! library's physics (the maths the FMUs serve through `fmi2GetDirectionalDerivative` in
//! Initialization Mode).
//!
//! ```text
//! cargo run --release --example lqr_sensitivity -- [NAME=VALUE ...] [--by NAME ...]
//! ```
//! `NAME=VALUE` sets a parameter (FMI names: M m l I g c b q_x q_x_dot q_theta q_theta_dot r
//! horizon terminal_weight h_riccati; the paper's values otherwise); `--by NAME` asks for `dK`
//! along that parameter (all served ones if none is given). Prints one JSON object,
//! `{"K": [...], "dK": {"r": [...], ...}}` (the gain at the start of the horizon); a refused
//! derivative or a bad argument is `error: ...` on stderr, exit 1.

use pendulum_fmu::physics::cartpole::CartPole;
use pendulum_fmu::physics::lqr::{design_gain_schedule, LqrDesign};
use pendulum_fmu::physics::sensitivity::{
    gain_schedule_tangent, ParameterDirection, SERVED_PARAMETERS,
};
use std::process::ExitCode;

fn json_gain(k: [f64; 4]) -> String {
    let entries: Vec<String> = k.iter().map(|v| format!("{v:e}")).collect();
    format!("[{}]", entries.join(", "))
}

fn run(args: &[String]) -> Result<String, String> {
    // The point is held as a direction-shaped value so that it is addressed by FMI name too.
    let mut point = ParameterDirection {
        plant: CartPole::PAPER,
        design: LqrDesign::PAPER_DEFAULT,
    };
    let mut by = Vec::new();
    let mut rest = args.iter();
    while let Some(arg) = rest.next() {
        if arg == "--by" {
            by.push(rest.next().ok_or("--by needs a parameter name")?.clone());
        } else if let Some((name, value)) = arg.split_once('=') {
            let value: f64 = value
                .parse()
                .map_err(|_| format!("{arg}: the value is not a number"))?;
            *point
                .parameter_mut(name)
                .ok_or_else(|| format!("{name} is not a parameter of the LQR design"))? = value;
        } else {
            return Err(format!(
                "unexpected argument {arg} (NAME=VALUE or --by NAME)"
            ));
        }
    }
    if by.is_empty() {
        by = SERVED_PARAMETERS.iter().map(|s| s.to_string()).collect();
    }
    let (plant, design) = (point.plant, point.design);
    let schedule = design_gain_schedule(&plant, &design, 0.0).map_err(|e| e.to_string())?;
    let mut derivatives = Vec::new();
    for name in &by {
        let direction = ParameterDirection::unit(name)
            .ok_or_else(|| format!("{name} is not a parameter of the LQR design"))?;
        let dk = gain_schedule_tangent(&plant, &design, 0.0, &direction)
            .map_err(|e| format!("d K / d {name}: {e}"))?;
        derivatives.push(format!("\"{name}\": {}", json_gain(dk.gain_at(0.0))));
    }
    Ok(format!(
        "{{\"K\": {}, \"dK\": {{{}}}}}",
        json_gain(schedule.gain_at(0.0)),
        derivatives.join(", ")
    ))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(json) => {
            println!("{json}");
            ExitCode::SUCCESS
        }
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
