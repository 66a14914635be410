//! `arm8r simulate`: one scenario offline.

use std::io::Write;
use std::path::{Path, PathBuf};

use arm8r::compare::{
    compare_arm, comparison_scene, filter_setting, witness_clearances, ComparisonScene, RunRecord,
};
use arm8r::{
    resolve_urdf, simulate, write_gif, write_svg, ArmModel, Error, ParamValue, Params, Pipeline,
    RunPicture, Scenario, SimOptions, SimRun,
};

use super::{parse_list, List};

#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// ROS 2 parameter file (e.g. config/seed_tprr.yaml); defaults are the study's values.
    /// With --scene it goes on top of the comparison's tuning, as `compare --config`.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Rerun scene INDEX of the comparison with seed SEED (as `compare` ran it).
    #[arg(long, value_name = "SEED:INDEX", value_parser = parse_scene)]
    scene: Option<(u64, u64)>,
    /// With --scene: obstacles per scene, as given to `compare` (at most 64).
    #[arg(long, default_value_t = 1, requires = "scene",
          value_parser = clap::value_parser!(u64).range(0..=arm8r::MAX_OBSTACLES as u64))]
    obstacles: u64,
    /// With --scene: the obstacles move, as `compare --moving`.
    #[arg(long, requires = "scene")]
    moving: bool,
    /// With --scene: the safety filter on or off, as `compare --filter`.
    #[arg(long, value_name = "on|off", requires = "scene")]
    filter: Option<String>,
    /// With --scene: instead of a controller's run, the witness — the certified
    /// collision-free motion within the limits the comparison found, if any (its --csv
    /// has q, q̇ and the swept clearance of every step; --svg and --gif draw it).
    #[arg(long, requires = "scene")]
    witness: bool,
    /// Controller: tprr, tprr_sr, apf or qp.
    #[arg(long)]
    controller: Option<String>,
    /// Goal X,Y [m].
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    goal: Option<List>,
    /// Obstacle X,Y[,R] [m] (repeatable; replaces the configured ones).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    obstacle: Vec<List>,
    /// Start configuration in degrees, comma-separated.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q0: Option<List>,
    /// Goal tolerance [m].
    #[arg(long)]
    eps: Option<f64>,
    /// Step budget.
    #[arg(long)]
    max_steps: Option<i64>,
    /// Write one row per step.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Write the summary as one JSON object.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Draw the run (arm poses, path, goal, obstacles).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Animate the run.
    #[arg(long)]
    gif: Option<PathBuf>,
}

fn parse_scene(s: &str) -> Result<(u64, u64), String> {
    let parsed = s
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse().ok()?, b.trim().parse().ok()?)));
    parsed.ok_or_else(|| format!("expected SEED:INDEX (two whole numbers), got '{s}'"))
}

/// The arm of the URDF a parameter table names (see [`resolve_urdf`]).
pub fn arm_for(params: &Params) -> Result<ArmModel, Error> {
    resolve_urdf(&params.settings().node.urdf)?.arm()
}

fn overrides(a: &SimulateArgs) -> Vec<(String, ParamValue)> {
    let mut out = Vec::new();
    if let Some(c) = &a.controller {
        out.push(("controller".into(), ParamValue::String(c.clone())));
    }
    if let Some(g) = &a.goal {
        out.push(("goal".into(), ParamValue::DoubleArray(g.0.clone())));
    }
    if !a.obstacle.is_empty() {
        let mut flat = Vec::new();
        for List(o) in &a.obstacle {
            flat.extend_from_slice(o);
            if o.len() == 2 {
                flat.push(0.0);
            }
        }
        out.push(("obstacles".into(), ParamValue::DoubleArray(flat)));
    }
    if let Some(q) = &a.q0 {
        let rad = q.0.iter().map(|d| d.to_radians()).collect();
        out.push(("initial_positions".into(), ParamValue::DoubleArray(rad)));
    }
    if let Some(e) = a.eps {
        out.push(("eps".into(), ParamValue::Double(e)));
    }
    if let Some(m) = a.max_steps {
        out.push(("max_steps".into(), ParamValue::Integer(m)));
    }
    out
}

/// What to run: a parameter table and its scenario, or a comparison scene.
struct Setup {
    params: Params,
    arm: ArmModel,
    scenario: Scenario,
    scene: Option<((u64, u64), ComparisonScene)>,
}

fn setup(a: &SimulateArgs) -> Result<Setup, Error> {
    for List(o) in &a.obstacle {
        if !(o.len() == 2 || o.len() == 3) {
            return Err(Error::input(
                "--obstacle",
                format!("expected X,Y or X,Y,R, got {o:?}"),
            ));
        }
    }
    let Some((seed, index)) = a.scene else {
        let mut params = match &a.config {
            Some(p) => Params::from_yaml_file(p)?,
            None => Params::new(),
        };
        params.set_many(overrides(a))?;
        let arm = arm_for(&params)?;
        let scenario = Scenario::from_settings(&arm, params.settings())?;
        return Ok(Setup {
            params,
            arm,
            scenario,
            scene: None,
        });
    };
    for (flag, given) in [
        ("--goal", a.goal.is_some()),
        ("--obstacle", !a.obstacle.is_empty()),
        ("--q0", a.q0.is_some()),
    ] {
        if given {
            return Err(Error::input(
                flag,
                "the scene of --scene sets it; leave it out",
            ));
        }
    }
    let controller = a.controller.as_deref().unwrap_or("tprr").parse()?;
    let filter = match a.filter.as_deref() {
        None => None,
        Some("on") => Some(true),
        Some("off") => Some(false),
        Some(other) => {
            return Err(Error::input(
                "--filter",
                format!("expected on or off, got '{other}'"),
            ))
        }
    };
    let file = match &a.config {
        Some(p) => {
            let shown = p.display().to_string();
            let text = arm8r::param_file::read(p)?;
            Some((shown, text))
        }
        None => None,
    };
    let mut scene = comparison_scene(
        seed,
        index,
        controller,
        file.as_ref(),
        filter,
        a.obstacles as usize,
        a.moving,
    )?;
    // --eps and --max-steps still apply (the run then differs from the comparison's).
    let extra: Vec<_> = overrides(a)
        .into_iter()
        .filter(|(k, _)| k == "eps" || k == "max_steps")
        .collect();
    scene.params.set_many(extra)?;
    Ok(Setup {
        params: scene.params.clone(),
        arm: compare_arm(),
        scenario: scene.scenario.clone(),
        scene: Some(((seed, index), scene)),
    })
}

pub fn run(a: SimulateArgs) -> Result<(), Error> {
    let Setup {
        params,
        arm,
        scenario,
        scene,
    } = setup(&a)?;
    let s = params.settings();
    if a.witness {
        let (_, sc) = scene.as_ref().expect("--witness requires --scene");
        return run_witness(&a, &arm, &scenario, sc);
    }
    if scenario.goal_out_of_reach(&arm) {
        eprintln!(
            "arm8r: warning: goal [{}, {}] is outside the arm's reach ({} m); the arm will stretch toward it",
            scenario.goal.x,
            scenario.goal.y,
            arm.reach()
        );
    }
    let mut pipeline = Pipeline::new(&arm, &s.pipeline)?;
    let record = a.csv.is_some() || a.svg.is_some() || a.gif.is_some();
    let run = simulate(
        &arm,
        &mut pipeline,
        &scenario,
        SimOptions::from_settings(s, record),
    );
    print_summary(&run);
    if let Some(p) = &a.json {
        let mut json = serde_json::to_value(&run.summary)
            .map_err(|e| Error::file(p.display().to_string(), e))?;
        json["scenario"] = scenario_json(&scenario);
        if let Some(((seed, index), sc)) = &scene {
            json["scene"] = serde_json::json!({
                "seed": seed, "index": index, "options": sc.options, "avoidable": sc.avoidable,
            });
            let rec = RunRecord::new(
                *seed,
                *index,
                filter_setting(&params),
                sc.avoidable,
                &run.summary,
            );
            json["record"] =
                serde_json::to_value(rec).map_err(|e| Error::file(p.display().to_string(), e))?;
        }
        let text = serde_json::to_string_pretty(&json)
            .map_err(|e| Error::file(p.display().to_string(), e))?;
        std::fs::write(p, text + "\n").map_err(|e| Error::file(p.display().to_string(), e))?;
    }
    if let Some(p) = &a.csv {
        write_csv(p, &run)?;
    }
    let title = format!(
        "{}: {} in {} steps",
        run.summary.controller, run.summary.measured.outcome, run.summary.steps
    );
    let pic = RunPicture {
        arm: &arm,
        trajectory: &run.trajectory,
        goal: scenario.goal,
        obstacles: &scenario.obstacles,
        title,
    };
    if let Some(p) = &a.svg {
        write_svg(p, &pic, 12)?;
    }
    if let Some(p) = &a.gif {
        write_gif(p, &pic, run.trajectory.len().min(300), 480)?;
    }
    Ok(())
}

/// The scenario as numbers anyone can recompute clearances from: the start pose, the goal
/// and each obstacle's centre, radius, influence and velocity at t = 0.
fn scenario_json(sc: &Scenario) -> serde_json::Value {
    let obstacles: Vec<_> = sc
        .obstacles
        .iter()
        .map(|o| {
            serde_json::json!({
                "center": [o.center.x, o.center.y], "radius": o.radius,
                "influence": o.influence, "velocity": [o.velocity.x, o.velocity.y],
            })
        })
        .collect();
    serde_json::json!({
        "q0": sc.q0, "goal": [sc.goal.x, sc.goal.y], "obstacles": obstacles,
    })
}

fn print_summary(run: &SimRun) {
    let s = &run.summary;
    let m = &s.measured;
    let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.3} {unit}"));
    println!("controller        {}", s.controller);
    println!("outcome           {}", m.outcome);
    println!("converged         {}", s.converged);
    println!("steps             {}", s.steps);
    println!("simulated time    {:.3} s", s.sim_time);
    println!("time to goal      {}", opt(s.time_to_goal, "s"));
    println!("final error       {:.3e} m", s.final_error);
    println!("min clearance     {:.4} m", s.min_clearance);
    println!("min swept clr.    {:.4} m", m.min_swept_clearance);
    if let Some(c) = &m.first_collision {
        println!(
            "first collision   step {}, link {}, obstacle {} ({})",
            c.step,
            c.link + 1,
            c.obstacle,
            if c.certain {
                "touching"
            } else {
                "not excluded"
            }
        );
    }
    println!("final clearance   {:.4} m", s.final_clearance);
    println!("tool path         {:.3} m", m.path_length);
    println!(
        "tool speed        {} cruise, {:.3} m/s peak",
        opt(m.cruise_tool_speed, "m/s"),
        m.peak_tool_speed
    );
    // The study's presets jump by 1e13 rad: exponents there, decimals elsewhere.
    let big = |v: f64| {
        if v.abs() < 1e4 {
            format!("{v:.3}")
        } else {
            format!("{v:.4e}")
        }
    };
    println!("peak joint speed  {} rad/s", big(m.peak_joint_speed));
    println!(
        "peak joint accel. {} rad/s²",
        big(m.peak_joint_acceleration)
    );
    println!("peak jerk         {} rad/s³", big(m.peak_jerk));
    println!("largest ‖Δq‖      {:.4e} rad", s.max_dq_norm);
    println!("largest |Δq_i|    {:.4e} rad", s.max_joint_step);
    println!("mean step cost    {:.2} µs", s.mean_step_us);
    if s.goal_out_of_reach {
        println!("note              goal outside the arm's reach");
    }
}

/// `--witness`: the scene's avoidability and, if witnessed, its witness written out.
fn run_witness(
    a: &SimulateArgs,
    arm: &ArmModel,
    scenario: &Scenario,
    sc: &ComparisonScene,
) -> Result<(), Error> {
    println!("avoidable         {}", sc.avoidable);
    let Some(w) = &sc.witness else {
        return Err(Error::input(
            "--witness",
            format!("the scene is {}: no witness to write", sc.avoidable),
        ));
    };
    for (start, steps, target) in &w.moves {
        let deg: Vec<String> = target
            .iter()
            .map(|v| format!("{:.1}", v.to_degrees()))
            .collect();
        println!(
            "move              at {:.2} s for {:.2} s to [{}]°",
            *start as f64 * sc.limits.dt,
            *steps as f64 * sc.limits.dt,
            deg.join(", ")
        );
    }
    let clearances = witness_clearances(arm, scenario, &sc.limits, w);
    let min = clearances.iter().copied().fold(f64::INFINITY, f64::min);
    println!("min swept clr.    {min:.4} m");
    if let Some(p) = &a.csv {
        let shown = p.display().to_string();
        let io = |e: std::io::Error| Error::file(&shown, e);
        let file = std::fs::File::create(p).map_err(io)?;
        let mut out = std::io::BufWriter::new(file);
        let n = arm.dof();
        let mut header = String::from("step,t");
        (1..=n).for_each(|i| header.push_str(&format!(",q{i}")));
        (1..=n).for_each(|i| header.push_str(&format!(",qdot{i}")));
        header.push_str(",swept_clearance");
        writeln!(out, "{header}").map_err(io)?;
        for (k, q) in w.q.iter().enumerate() {
            let mut line = format!("{},{}", k, k as f64 * sc.limits.dt);
            q.iter().for_each(|v| line.push_str(&format!(",{v}")));
            match w.qdot.get(k) {
                Some(rate) => {
                    rate.iter().for_each(|v| line.push_str(&format!(",{v}")));
                    line.push_str(&format!(",{}", clearances[k]));
                }
                None => line.push_str(&",".repeat(n + 1)),
            }
            writeln!(out, "{line}").map_err(io)?;
        }
        out.flush().map_err(io)?;
    }
    let pic = RunPicture {
        arm,
        trajectory: &w.q,
        goal: scenario.goal,
        obstacles: &scenario.obstacles,
        title: format!("witness: {} move(s)", w.moves.len()),
    };
    if let Some(p) = &a.svg {
        write_svg(p, &pic, 12)?;
    }
    if let Some(p) = &a.gif {
        write_gif(p, &pic, w.q.len().min(300), 480)?;
    }
    Ok(())
}

fn write_csv(path: &Path, run: &SimRun) -> Result<(), Error> {
    let shown = path.display().to_string();
    let file = std::fs::File::create(path).map_err(|e| Error::file(&shown, e))?;
    let mut w = std::io::BufWriter::new(file);
    let n = run.records.first().map_or(0, |r| r.q.len());
    let mut header = String::from("step,t");
    for i in 1..=n {
        header.push_str(&format!(",q{i}"));
    }
    header.push_str(",ee_x,ee_y,cp_x,cp_y,clearance,error,swept_clearance,status");
    let io = |e: std::io::Error| Error::file(&shown, e);
    writeln!(w, "{header}").map_err(io)?;
    for r in &run.records {
        let mut line = format!("{},{}", r.step, r.t);
        for q in &r.q {
            line.push_str(&format!(",{q}"));
        }
        let num = |v: f64| {
            if v.is_finite() {
                v.to_string()
            } else {
                String::new()
            }
        };
        line.push_str(&format!(
            ",{},{},{},{},{},{},{},{}",
            r.ee.x,
            r.ee.y,
            num(r.cp.x),
            num(r.cp.y),
            num(r.clearance),
            r.error,
            num(r.swept_clearance),
            r.status.map_or(String::new(), |s| s.code().to_string()),
        ));
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)
}
