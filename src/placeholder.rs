//! TEMPORARY stand-in for the lead's "Core: controllers" API so the node shell builds.
//! Deleted when main's controllers land.
#![allow(missing_docs, clippy::new_without_default)]

use std::path::Path;

use nalgebra::{Matrix2xX, Vector2};

use crate::{
    closest_point, forward_kinematics, point_jacobian, tool_jacobian, ArmModel, ArmPose,
    ClosestPoint, ClosestPointMethod, Error, Obstacle, RowSvd,
};

#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    DoubleArray(Vec<f64>),
}

pub struct ParamSpec {
    pub name: &'static str,
    pub default: ParamValue,
    pub description: &'static str,
    pub read_only: bool,
}

fn specs_table() -> Vec<ParamSpec> {
    use ParamValue::*;
    let s = |name, default, description, read_only| ParamSpec {
        name,
        default,
        description,
        read_only,
    };
    vec![
        s("controller", String("tprr".into()), "controller", false),
        s("rate_hz", Double(100.0), "loop rate", false),
        s("dt", Double(0.01), "sim step", false),
        s("eps", Double(0.01), "goal tolerance", false),
        s("gain", Double(2.0), "task gain", false),
        s("avoid_gain", Double(1.0), "avoid gain", false),
        s("influence_radius", Double(0.3), "rho0", false),
        s("velocity_limit", Double(1.5), "joint velocity limit", false),
        s(
            "initial_positions",
            DoubleArray(vec![0.3, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2]),
            "q0",
            true,
        ),
        s("goal", DoubleArray(vec![3.0, 4.0]), "goal", false),
        s(
            "obstacles",
            DoubleArray(vec![2.0, 2.0, 0.0]),
            "x y r ...",
            false,
        ),
        s("mode", String("sim".into()), "sim|external", true),
        s("urdf", String("urdf/arm8r.urdf".into()), "urdf path", true),
        s(
            "command_topic",
            String("/forward_velocity_controller/commands".into()),
            "cmd topic",
            true,
        ),
        s("state_timeout", Double(0.5), "stale after", false),
    ]
}

static SPECS: std::sync::OnceLock<Vec<ParamSpec>> = std::sync::OnceLock::new();

#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    values: Vec<(&'static str, ParamValue)>,
}

impl Params {
    pub fn new() -> Params {
        Params {
            values: Self::specs()
                .iter()
                .map(|s| (s.name, s.default.clone()))
                .collect(),
        }
    }
    pub fn node_default() -> Params {
        Self::new()
    }
    pub fn specs() -> &'static [ParamSpec] {
        SPECS.get_or_init(specs_table)
    }
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.iter().find(|(n, _)| *n == name).map(|(_, v)| v)
    }
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParamValue)> {
        self.values.iter().map(|(n, v)| (*n, v))
    }
    pub fn set(&mut self, name: &str, value: ParamValue) -> Result<(), Error> {
        let slot = self
            .values
            .iter_mut()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| Error::config(name, "unknown parameter"))?;
        if std::mem::discriminant(&slot.1) != std::mem::discriminant(&value) {
            return Err(Error::config(name, "wrong type"));
        }
        if let ParamValue::Double(d) = value {
            if !(d.is_finite() && d > 0.0) {
                return Err(Error::config(name, format!("must be > 0, got {d}")));
            }
            if name == "rate_hz" && d > 2000.0 {
                return Err(Error::config(name, format!("must be <= 2000, got {d}")));
            }
        }
        if let ParamValue::String(s) = &value {
            if name == "controller" && !["tprr", "apf"].contains(&s.as_str()) {
                return Err(Error::config(name, format!("unknown controller '{s}'")));
            }
            if name == "mode" && !["sim", "external"].contains(&s.as_str()) {
                return Err(Error::config(name, format!("unknown mode '{s}'")));
            }
        }
        slot.1 = value;
        Ok(())
    }
    pub fn from_yaml_file(path: &Path) -> Result<Params, Error> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::file(path.display().to_string(), e))?;
        let doc: serde_yaml::Value =
            serde_yaml::from_str(&text).map_err(|e| Error::file(path.display().to_string(), e))?;
        let mut p = Params::new();
        let map = doc
            .as_mapping()
            .and_then(|m| m.values().next())
            .and_then(|v| v.get("ros__parameters"))
            .and_then(|v| v.as_mapping())
            .cloned()
            .unwrap_or_default();
        for (k, v) in map {
            let k = k.as_str().unwrap_or_default().to_string();
            let pv = match v {
                serde_yaml::Value::Bool(b) => ParamValue::Bool(b),
                serde_yaml::Value::Number(n)
                    if n.is_i64() && !matches!(p.get(&k), Some(ParamValue::Double(_))) =>
                {
                    ParamValue::Integer(n.as_i64().unwrap())
                }
                serde_yaml::Value::Number(n) => ParamValue::Double(n.as_f64().unwrap()),
                serde_yaml::Value::String(s) => ParamValue::String(s),
                serde_yaml::Value::Sequence(s) => {
                    ParamValue::DoubleArray(s.iter().filter_map(|x| x.as_f64()).collect())
                }
                _ => return Err(Error::config(k, "unsupported")),
            };
            p.set(&k, pv)
                .map_err(|e| e.in_file(&path.display().to_string()))?;
        }
        Ok(p)
    }
    fn f(&self, name: &str) -> f64 {
        match self.get(name) {
            Some(ParamValue::Double(d)) => *d,
            _ => 0.0,
        }
    }
    fn s(&self, name: &str) -> String {
        match self.get(name) {
            Some(ParamValue::String(d)) => d.clone(),
            _ => String::new(),
        }
    }
    fn a(&self, name: &str) -> Vec<f64> {
        match self.get(name) {
            Some(ParamValue::DoubleArray(d)) => d.clone(),
            _ => vec![],
        }
    }
    pub fn settings(&self) -> Settings {
        let g = self.a("goal");
        let influence = self.f("influence_radius");
        Settings {
            controller: self.s("controller"),
            dt: self.f("dt"),
            eps: self.f("eps"),
            initial_positions: self.a("initial_positions"),
            goal: Vector2::new(g[0], g[1]),
            obstacles: self
                .a("obstacles")
                .chunks_exact(3)
                .map(|c| Obstacle::disc(c[0], c[1], c[2], influence))
                .collect(),
            influence_radius: influence,
            gain: self.f("gain"),
            avoid_gain: self.f("avoid_gain"),
            velocity_limit: self.f("velocity_limit"),
            node: NodeSettings {
                mode: if self.s("mode") == "external" {
                    Mode::External
                } else {
                    Mode::Sim
                },
                rate_hz: self.f("rate_hz"),
                urdf: self.s("urdf"),
                command_topic: self.s("command_topic"),
                state_timeout: self.f("state_timeout"),
            },
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Sim,
    External,
}

#[derive(Debug, Clone)]
pub struct NodeSettings {
    pub mode: Mode,
    pub rate_hz: f64,
    pub urdf: String,
    pub command_topic: String,
    pub state_timeout: f64,
}

#[derive(Debug, Clone)]
pub struct Settings {
    pub controller: String,
    pub dt: f64,
    pub eps: f64,
    pub initial_positions: Vec<f64>,
    pub goal: Vector2<f64>,
    pub obstacles: Vec<Obstacle>,
    pub influence_radius: f64,
    pub gain: f64,
    pub avoid_gain: f64,
    pub velocity_limit: f64,
    pub node: NodeSettings,
}

pub struct ControlInput<'a> {
    pub q: &'a [f64],
    pub goal: Vector2<f64>,
    pub obstacles: &'a [Obstacle],
    pub dt: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StatusCode {
    Ok,
    GoalReached,
    UnreachableGoal,
    AvoidingObstacle,
    NearSingularity,
    JointLimit,
    VelocityLimited,
    StaleState,
    InvalidInput,
    SolverFailure,
}

impl StatusCode {
    pub fn text(&self) -> &'static str {
        match self {
            StatusCode::Ok => "moving to goal",
            StatusCode::GoalReached => "goal reached",
            StatusCode::UnreachableGoal => "goal out of reach",
            StatusCode::AvoidingObstacle => "avoiding obstacle",
            StatusCode::NearSingularity => "near singularity",
            StatusCode::JointLimit => "joint limit",
            StatusCode::VelocityLimited => "velocity limited",
            StatusCode::StaleState => "stale joint state",
            StatusCode::InvalidInput => "invalid input",
            StatusCode::SolverFailure => "solver failure",
        }
    }
    pub fn level(&self) -> u8 {
        match self {
            StatusCode::Ok | StatusCode::GoalReached => 0,
            StatusCode::StaleState | StatusCode::InvalidInput | StatusCode::SolverFailure => 2,
            _ => 1,
        }
    }
    pub fn code(&self) -> i32 {
        *self as i32
    }
}

#[derive(Debug, Clone, Copy)]
pub struct StepReport {
    pub goal_error: f64,
    pub min_clearance: f64,
    pub avoidance_active: bool,
    pub sigma_min: f64,
    pub velocity_scale: f64,
    pub status: StatusCode,
}

pub struct Pipeline {
    arm: ArmModel,
    settings: Settings,
    pose: ArmPose,
    jac: Matrix2xX<f64>,
    svd: RowSvd,
    cps: Vec<ClosestPoint>,
}

impl Pipeline {
    pub fn new(arm: &ArmModel, settings: &Settings) -> Result<Pipeline, Error> {
        let n = arm.dof();
        Ok(Pipeline {
            arm: arm.clone(),
            settings: settings.clone(),
            pose: ArmPose::new(n),
            jac: Matrix2xX::zeros(n),
            svd: RowSvd::new(n),
            cps: Vec::new(),
        })
    }
    pub fn controller_name(&self) -> &str {
        &self.settings.controller
    }
    pub fn step(&mut self, input: &ControlInput, qdot: &mut [f64]) -> StepReport {
        let s = &self.settings;
        forward_kinematics(&self.arm, input.q, &mut self.pose);
        tool_jacobian(&self.pose, &mut self.jac);
        self.svd.factor(&self.jac);
        let err = input.goal - self.pose.tool();
        let e = err.norm();
        let reached = e < s.eps;
        let v = if reached {
            Vector2::zeros()
        } else {
            err * s.gain
        };
        self.svd.solve(&v, 0.05, qdot);
        self.cps.clear();
        let mut min_c = f64::INFINITY;
        let mut active = false;
        let mut jo = Matrix2xX::zeros(self.arm.dof());
        for o in input.obstacles {
            let cp = closest_point(&self.pose, o, ClosestPointMethod::Exact);
            min_c = min_c.min(cp.clearance);
            if cp.clearance < o.influence {
                active = true;
                point_jacobian(&self.pose, cp.link, cp.s, &mut jo);
                let mag = s.avoid_gain * (o.influence - cp.clearance) / o.influence.max(1e-6);
                let push = cp.direction * mag;
                for (j, qd) in qdot.iter_mut().enumerate() {
                    *qd += jo[(0, j)] * push.x + jo[(1, j)] * push.y;
                }
            }
            self.cps.push(cp);
        }
        let mut scale: f64 = 1.0;
        for (qd, lim) in qdot.iter_mut().zip(self.arm.velocity_limits()) {
            if !qd.is_finite() {
                *qd = 0.0;
            }
            let lim = lim.min(s.velocity_limit);
            if qd.abs() > lim {
                scale = scale.min(lim / qd.abs());
            }
        }
        qdot.iter_mut().for_each(|q| *q *= scale);
        let status = if reached {
            StatusCode::GoalReached
        } else if input.goal.norm() > self.arm.reach() {
            StatusCode::UnreachableGoal
        } else if active {
            StatusCode::AvoidingObstacle
        } else {
            StatusCode::Ok
        };
        StepReport {
            goal_error: e,
            min_clearance: min_c,
            avoidance_active: active,
            sigma_min: self.svd.sigma_min(),
            velocity_scale: scale,
            status,
        }
    }
    pub fn closest_points(&self) -> &[ClosestPoint] {
        &self.cps
    }
}

pub fn load_urdf(path: impl AsRef<Path>) -> Result<ArmModel, Error> {
    if !path.as_ref().exists() {
        return Err(Error::urdf(path.as_ref().display().to_string(), "missing"));
    }
    ArmModel::uniform(8, 1.0, 1.5)
}

pub fn generate_urdf(arm: &ArmModel) -> String {
    format!(
        "<robot name=\"arm8r\"><!-- placeholder {} joints --></robot>",
        arm.dof()
    )
}
