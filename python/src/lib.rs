//! `fleetcredit._core`: the Rust side of the Python package. One class, [`Env`] (a warehouse
//! or an effort game behind one interface), and the functions the package's evaluation and
//! Ray sweep call. `fleetcredit/env.py` builds the PettingZoo environment over it.
//!
//! Every error crosses into Python as an exception carrying the Rust message (with its
//! causes); nothing here panics on user input. Arrays cross as little-endian bytes that the
//! Python side views with `numpy.frombuffer`, so no numpy crate is needed.

use fleetcredit::credit::CreditKind;
use fleetcredit::credit::ground_truth::{Branches, DecisionPoint, Truth};
use fleetcredit::detect::Detector;
use fleetcredit::effort::EffortGame;
use fleetcredit::env::{ActionMask, MultiAgentEnv, WarehouseEnv};
use fleetcredit::experiment::{self, Experiment, HeuristicConfig, Loaded, Request, Seeds};
use fleetcredit::jobs::evaluate;
use fleetcredit::jobs::sweep::{SweepCell, find_run, sweep_cell, sweep_cells};
use fleetcredit::jobs::sweep_csv::{RunsOf, SWEEP_HEADER, SweepCsv, parse_row, row_line};
use fleetcredit::policy::{
    Decision, FleetPolicy, ScriptedKind, ScriptedPolicy, sample_seed, uniform,
};
use fleetcredit::scenario::Override;
use fleetcredit::sim::{Event, Statics};
use fleetcredit::train::TrainSettings;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use fleetcredit::error::chain as message;

fn value_error(e: impl std::error::Error) -> PyErr {
    PyValueError::new_err(message(&e))
}

/// A Python value as a TOML value (int, float, bool, str, or a list of them).
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract().map_err(|_| {
            PyValueError::new_err(format!("override {key}: integer out of range"))
        })?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(list) = v.cast::<PyList>() {
        return list
            .iter()
            .map(|x| toml_value(key, &x))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    Err(PyValueError::new_err(format!(
        "override {key}: a {} is not a scenario value (int, float, bool, str or a list of them)",
        v.get_type().name()?
    )))
}

fn overrides(items: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<Override>> {
    let Some(items) = items else {
        return Ok(Vec::new());
    };
    items
        .iter()
        .map(|(k, v)| {
            let key: String = k
                .extract()
                .map_err(|_| PyValueError::new_err("override keys are strings"))?;
            Ok(Override::new(key.clone(), toml_value(&key, &v)?)
                .from(format!("overrides['{key}']")))
        })
        .collect()
}

/// The warehouse experiment in scenario `name` (the experiment file `experiment`, or the
/// scenario's default, with overrides), or a ValueError naming what is wrong.
fn warehouse(name: &str, experiment: Option<&str>, over: &[Override]) -> PyResult<Experiment> {
    experiment::load_warehouse(&Request {
        scenario: name,
        experiment,
        overrides: over,
    })
    .map_err(value_error)
}

/// An override a keyword argument makes.
fn keyword(key: &str, value: toml::Value, argument: &str) -> Override {
    Override::new(key, value).from(argument)
}

/// The game behind an [`Env`].
#[derive(Clone)]
#[allow(clippy::large_enum_variant)] // one per Env; boxing would only add an indirection
enum Game {
    Warehouse(WarehouseEnv),
    Effort(EffortGame),
}

/// Runs `$body` with `$e` bound to the game's environment, whichever it is.
macro_rules! on_game {
    ($game:expr, $e:ident => $body:expr) => {
        match $game {
            Game::Warehouse($e) => $body,
            Game::Effort($e) => $body,
        }
    };
}

/// One environment: a warehouse or an effort game, its episode seed and decision index.
#[pyclass(module = "fleetcredit._core", name = "Env")]
#[derive(Clone)]
struct Env {
    game: Game,
    name: String,
    kind: &'static str,
    /// The scenario's version.
    version: u32,
    seed: u64,
    /// The scripted reference of the experiment (warehouse).
    heuristic: HeuristicConfig,
    /// Decision index within the episode (the dice of policies depend on it).
    decision: u32,
    /// Discount and horizon (decisions) of the ground truth, from the experiment's `[training]`.
    gamma: f64,
    horizon: usize,
}

/// A policy that picks uniformly among the available actions with the episode's dice.
struct Uniform;

impl<E: MultiAgentEnv> FleetPolicy<E> for Uniform {
    fn name(&self) -> String {
        "uniform".into()
    }
    fn act(&self, _: &E, d: &mut Decision) {
        for i in 0..d.masks.len() {
            let actions: Vec<usize> = d.masks[i].iter().collect();
            let k = ((d.uniform(i) * actions.len() as f32) as usize).min(actions.len() - 1);
            d.actions.push(actions[k]);
        }
    }
}

/// The policy that drives ground-truth branches from Python: a built-in one, or a Python
/// callable through `adapter(observations, masks, dice, decision)` (one action per agent).
/// The branches run without the GIL; every [`SIGNAL_EVERY`] decisions a built-in policy takes
/// it back to let Python's signals (Ctrl-C) through. The first error (a signal, an exception
/// the callable raised, an illegal action) sets `stop`, so no further branch is simulated
/// ([`Branches::stop_when`]), and is raised when the call returns; meanwhile the agents take
/// their first available action, so the simulation never sees an illegal one.
struct Watched<'a, E> {
    builtin: Option<&'a dyn FleetPolicy<E>>,
    adapter: Option<Py<PyAny>>,
    stop: AtomicBool,
    error: Mutex<Option<PyErr>>,
    calls: AtomicUsize,
}

/// How often (in decisions) branches driven by a built-in policy check Python's signals.
const SIGNAL_EVERY: usize = 64;

impl<E: MultiAgentEnv> Watched<'_, E> {
    fn fail(&self, e: PyErr) {
        if let Ok(mut slot) = self.error.lock() {
            slot.get_or_insert(e);
        }
        self.stop.store(true, Ordering::Relaxed);
    }

    fn ask(&self, adapter: &Py<PyAny>, env: &E, d: &Decision) -> PyResult<Vec<usize>> {
        Python::attach(|py| {
            let (obs, masks) = (observation_bytes(py, env), mask_bytes(py, env));
            let dice: Vec<f32> = (0..env.n_agents()).map(|i| d.uniform(i)).collect();
            let actions: Vec<usize> = adapter
                .call1(py, (obs, masks, dice, d.step))?
                .extract(py)
                .map_err(|_| {
                    PyValueError::new_err(
                        "a policy returns a dict from agent name to a non-negative action index",
                    )
                })?;
            if actions.len() != env.n_agents() {
                return Err(PyValueError::new_err(format!(
                    "the policy returned {} actions for {} agents",
                    actions.len(),
                    env.n_agents()
                )));
            }
            if let Some((i, a)) = actions
                .iter()
                .enumerate()
                .find(|(i, a)| !d.masks[*i].contains(**a))
            {
                return Err(PyValueError::new_err(format!(
                    "the policy gave agent {i} action {a}, which is not available to it at decision {}",
                    d.step
                )));
            }
            Ok(actions)
        })
    }
}

impl<E: MultiAgentEnv> FleetPolicy<E> for Watched<'_, E> {
    fn name(&self) -> String {
        "python".into()
    }
    fn act(&self, env: &E, d: &mut Decision) {
        if !self.stop.load(Ordering::Relaxed) {
            let k = self.calls.fetch_add(1, Ordering::Relaxed);
            match (&self.adapter, self.builtin) {
                (Some(adapter), _) => match self.ask(adapter, env, d) {
                    Ok(actions) => return d.actions.extend(actions),
                    Err(e) => self.fail(e),
                },
                (None, Some(policy)) => {
                    let signal = k
                        .is_multiple_of(SIGNAL_EVERY)
                        .then(|| Python::attach(|py| py.check_signals()));
                    if let Some(Err(e)) = signal {
                        self.fail(e);
                    }
                    if !self.stop.load(Ordering::Relaxed) {
                        return policy.act(env, d);
                    }
                }
                (None, None) => {}
            }
        }
        let first = |m: ActionMask| m.iter().next().expect("a mask is never empty");
        d.actions.extend(d.masks.iter().map(|&m| first(m)));
    }
}

fn observation_bytes<'py, E: MultiAgentEnv>(py: Python<'py>, env: &E) -> Bound<'py, PyBytes> {
    let dim = env.obs_dim();
    let mut v = vec![0f32; env.n_agents() * dim];
    for i in 0..env.n_agents() {
        env.observe(i, &mut v[i * dim..(i + 1) * dim]);
    }
    f32_bytes(py, &v)
}

fn mask_bytes<'py, E: MultiAgentEnv>(py: Python<'py>, env: &E) -> Bound<'py, PyBytes> {
    let k = env.n_actions();
    let mut v = vec![0u8; env.n_agents() * k];
    for i in 0..env.n_agents() {
        let m = env.available_actions(i);
        for a in 0..k {
            v[i * k + a] = m.contains(a) as u8;
        }
    }
    PyBytes::new(py, &v)
}

fn f32_bytes<'py>(py: Python<'py>, v: &[f32]) -> Bound<'py, PyBytes> {
    let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    PyBytes::new(py, &bytes)
}

#[pymethods]
impl Env {
    /// `Env(scenario, seed=None, overrides=None)`: the scenario's episode `seed` (its own
    /// seed if None), with `overrides` ({"orders.arrival_rate_per_s": 0.2, ...}) applied to
    /// the scenario file before it is checked.
    #[new]
    #[pyo3(signature = (scenario, seed=None, overrides=None))]
    fn new(
        scenario: &str,
        seed: Option<u64>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Env> {
        let over = self::overrides(overrides)?;
        let request = Request {
            scenario,
            experiment: None,
            overrides: &over,
        };
        match experiment::load(&request).map_err(value_error)? {
            Loaded::Warehouse(e) => {
                let name = e.scenario.config.name.clone();
                let statics = Arc::new(Statics::new(e.scenario.clone()));
                let seed = seed.unwrap_or(e.eval_seed);
                let settings = TrainSettings::new(&statics, &e.training, 0);
                Ok(Env {
                    game: Game::Warehouse(WarehouseEnv::new(Arc::clone(&statics), seed)),
                    name,
                    kind: "warehouse",
                    version: e.scenario.config.version,
                    heuristic: e.heuristic.clone(),
                    seed,
                    decision: 0,
                    gamma: settings.gamma,
                    horizon: settings.horizon,
                })
            }
            Loaded::Effort(c) => {
                let seed = seed.unwrap_or(c.seed);
                let mut game = EffortGame::from_config(&c.game);
                game.reset(seed);
                Ok(Env {
                    game: Game::Effort(game),
                    name: c.name,
                    kind: "effort",
                    version: c.version,
                    heuristic: HeuristicConfig::default(),
                    seed,
                    decision: 0,
                    gamma: 1.0,
                    horizon: 1,
                })
            }
            Loaded::EffortScaling(c) => Err(PyValueError::new_err(format!(
                "{} is a team-size study, not an environment: name an effort or warehouse scenario",
                c.name
            ))),
        }
    }

    #[getter]
    fn name(&self) -> String {
        self.name.clone()
    }
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }
    /// The scenario's version (bumped whenever a change can move results).
    #[getter]
    fn version(&self) -> u32 {
        self.version
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.seed
    }
    /// The decision index within the episode.
    #[getter]
    fn decision(&self) -> u32 {
        self.decision
    }
    #[getter]
    fn n_agents(&self) -> usize {
        on_game!(&self.game, e => e.n_agents())
    }
    #[getter]
    fn n_actions(&self) -> usize {
        on_game!(&self.game, e => e.n_actions())
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        on_game!(&self.game, e => e.obs_dim())
    }
    #[getter]
    fn state_dim(&self) -> usize {
        on_game!(&self.game, e => e.state_dim())
    }
    #[getter]
    fn noop_action(&self) -> usize {
        on_game!(&self.game, e => e.noop_action())
    }
    #[getter]
    fn action_names(&self) -> Vec<&'static str> {
        on_game!(&self.game, e => (0..e.n_actions()).map(|a| e.action_name(a)).collect())
    }
    #[getter]
    fn done(&self) -> bool {
        on_game!(&self.game, e => e.is_done())
    }
    /// Simulated seconds since the episode began (0 in the effort game).
    #[getter]
    fn time_s(&self) -> f64 {
        match &self.game {
            Game::Warehouse(e) => e.world().time_s(),
            Game::Effort(_) => 0.0,
        }
    }
    /// The ground truth's default horizon (decisions) and discount, from the experiment's `[training]`.
    #[getter]
    fn horizon(&self) -> usize {
        self.horizon
    }
    #[getter]
    fn gamma(&self) -> f64 {
        self.gamma
    }

    /// Starts episode `seed`.
    fn reset(&mut self, seed: u64) {
        self.seed = seed;
        self.decision = 0;
        on_game!(&mut self.game, e => e.reset(seed));
    }

    /// Every agent's observation: `n_agents x obs_dim` float32, little-endian bytes.
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        on_game!(&self.game, e => observation_bytes(py, e))
    }

    /// Every agent's available actions: `n_agents x n_actions` uint8 (1 = available).
    fn masks<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        on_game!(&self.game, e => mask_bytes(py, e))
    }

    /// The global state the centralized critics see: `state_dim` float32.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        on_game!(&self.game, e => {
            let mut v = vec![0f32; e.state_dim()];
            e.global_state(&mut v);
            f32_bytes(py, &v)
        })
    }

    /// Applies one action per agent: returns (team reward, done, info). In the warehouse,
    /// info has `orders_completed` (this step), `completed_by` (a robot per completion),
    /// `stranded` (robots that ran out of battery this step), `energy` (per robot, this
    /// step) and `time_s`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Vec<usize>,
    ) -> PyResult<(f64, bool, Bound<'py, PyDict>)> {
        let info = PyDict::new(py);
        let transition = match &mut self.game {
            Game::Warehouse(env) => {
                let before: Vec<f64> = env
                    .world()
                    .robots()
                    .iter()
                    .map(|r| r.tally.energy)
                    .collect();
                let mut events = Vec::new();
                let t = py
                    .detach(|| env.step(&actions, &mut events))
                    .map_err(value_error)?;
                let mut completed_by = Vec::new();
                let mut stranded = Vec::new();
                for ev in &events {
                    match ev {
                        Event::OrderCompleted { robot, .. } => completed_by.push(robot.index()),
                        Event::RobotStranded { robot } => stranded.push(robot.index()),
                        _ => {}
                    }
                }
                let energy: Vec<f64> = env
                    .world()
                    .robots()
                    .iter()
                    .zip(&before)
                    .map(|(r, b)| r.tally.energy - b)
                    .collect();
                info.set_item("orders_completed", completed_by.len())?;
                info.set_item("completed_by", completed_by)?;
                info.set_item("stranded", stranded)?;
                info.set_item("energy", energy)?;
                info.set_item("time_s", env.world().time_s())?;
                t
            }
            Game::Effort(env) => env.step(&actions, &mut Vec::new()).map_err(value_error)?,
        };
        self.decision += 1;
        Ok((transition.reward, transition.done, info))
    }

    /// An independent copy: the same state and the same future dice (order stream, noise).
    fn clone(&self) -> Env {
        Clone::clone(self)
    }

    fn __copy__(&self) -> Env {
        Clone::clone(self)
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Env {
        Clone::clone(self)
    }

    /// Every agent's uniform number in [0, 1) at this decision: the dice the built-in
    /// stochastic policies draw from, a pure function of (episode seed, decision, agent).
    fn dice(&self) -> Vec<f32> {
        let n = on_game!(&self.game, e => e.n_agents());
        (0..n)
            .map(|i| uniform(sample_seed(self.seed), self.decision, i))
            .collect()
    }

    /// The scripted heuristic fleet's joint action now (the warehouse's reference rule).
    fn heuristic_actions(&self) -> PyResult<Vec<usize>> {
        match &self.game {
            Game::Warehouse(env) => {
                if env.is_done() {
                    return Err(PyRuntimeError::new_err(
                        "the episode is over; reset the environment",
                    ));
                }
                let policy = ScriptedPolicy::new(ScriptedKind::Heuristic, &self.heuristic);
                let mut d = Decision::new(env, sample_seed(self.seed), false);
                d.begin(env, self.decision);
                policy.act(env, &mut d);
                Ok(d.actions)
            }
            Game::Effort(_) => Err(PyValueError::new_err(
                "the effort game has no scripted heuristic",
            )),
        }
    }

    /// Ground-truth credit of the joint action `actions` at this decision, by re-simulating
    /// cloned worlds with the same dice: `truth` is "difference", "aristocrat" or "shapley";
    /// `policy` drives the branches after the first decision ("heuristic", "uniform", or a
    /// Python adapter called as adapter(obs_bytes, mask_bytes, dice, decision)); `probs`
    /// (`n_agents x n_actions`, row-major) is pi at this decision, which the aristocrat
    /// utility needs; `horizon` is in decisions (None: the scenario's; 0: to the episode's
    /// end). Returns (credit per agent, branches simulated, decisions simulated).
    #[pyo3(signature = (actions, truth, policy, probs=None, horizon=None, shapley_seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn ground_truth(
        &self,
        py: Python<'_>,
        actions: Vec<usize>,
        truth: &str,
        policy: &Bound<'_, PyAny>,
        probs: Option<Vec<f32>>,
        horizon: Option<usize>,
        shapley_seed: u64,
    ) -> PyResult<(Vec<f64>, usize, usize)> {
        let heuristic = ScriptedPolicy::new(ScriptedKind::Heuristic, &self.heuristic);
        match &self.game {
            Game::Warehouse(env) => self.truth_of(
                py,
                env,
                Some(&heuristic),
                &actions,
                truth,
                policy,
                probs,
                horizon,
                shapley_seed,
            ),
            Game::Effort(env) => self.truth_of(
                py,
                env,
                None,
                &actions,
                truth,
                policy,
                probs,
                horizon,
                shapley_seed,
            ),
        }
    }

    /// The episode so far as the Rust report counts it (warehouse only): team return is not
    /// kept here (the Python side sums its rewards), the rest is the world's own tally.
    fn tally<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let Game::Warehouse(env) = &self.game else {
            return Err(PyValueError::new_err("the effort game has no tally"));
        };
        let w = env.world();
        let d = PyDict::new(py);
        let counts = w.orders().counts();
        d.set_item("orders_completed", counts.completed)?;
        d.set_item("orders_rejected", counts.rejected)?;
        d.set_item("time_s", w.time_s())?;
        d.set_item(
            "deliveries",
            w.robots()
                .iter()
                .map(|r| r.tally.deliveries)
                .collect::<Vec<_>>(),
        )?;
        d.set_item(
            "energy",
            w.robots()
                .iter()
                .map(|r| r.tally.energy)
                .collect::<Vec<_>>(),
        )?;
        d.set_item(
            "idle_s",
            w.robots()
                .iter()
                .map(|r| r.tally.idle_s)
                .collect::<Vec<_>>(),
        )?;
        Ok(d)
    }
}

impl Env {
    #[allow(clippy::too_many_arguments)]
    fn truth_of<E: MultiAgentEnv>(
        &self,
        py: Python<'_>,
        env: &E,
        heuristic: Option<&dyn FleetPolicy<E>>,
        actions: &[usize],
        truth: &str,
        policy: &Bound<'_, PyAny>,
        probs: Option<Vec<f32>>,
        horizon: Option<usize>,
        shapley_seed: u64,
    ) -> PyResult<(Vec<f64>, usize, usize)> {
        if env.is_done() {
            return Err(PyRuntimeError::new_err(
                "the episode is over; reset the environment",
            ));
        }
        let truth: Truth = truth.parse().map_err(PyValueError::new_err)?;
        let (n, k) = (env.n_agents(), env.n_actions());
        if actions.len() != n {
            return Err(PyValueError::new_err(format!(
                "expected {n} actions (one per agent), got {}",
                actions.len()
            )));
        }
        let masks: Vec<ActionMask> = (0..n).map(|i| env.available_actions(i)).collect();
        if let Some((i, a)) = actions
            .iter()
            .enumerate()
            .find(|(i, a)| !masks[*i].contains(**a))
        {
            return Err(PyValueError::new_err(format!(
                "agent {i} was given action {a}, which is not available to it"
            )));
        }
        let probs = match (truth, probs) {
            (_, Some(p)) if p.len() != n * k => {
                return Err(PyValueError::new_err(format!(
                    "probs has {} numbers; expected n_agents x n_actions = {}",
                    p.len(),
                    n * k
                )));
            }
            (_, Some(p)) if p.iter().any(|x| !x.is_finite() || *x < 0.0) => {
                return Err(PyValueError::new_err(
                    "probs must be finite and non-negative",
                ));
            }
            (_, Some(p)) => {
                if let Some(i) =
                    (0..n).find(|&i| masks[i].iter().map(|a| p[i * k + a]).sum::<f32>() <= 0.0)
                {
                    return Err(PyValueError::new_err(format!(
                        "probs give agent {i}'s available actions no weight"
                    )));
                }
                p
            }
            (Truth::Aristocrat, None) => {
                return Err(PyValueError::new_err(
                    "the aristocrat utility needs probs: every agent's pi at this decision",
                ));
            }
            (_, None) => {
                let mut p = vec![0f32; n * k];
                for (i, &a) in actions.iter().enumerate() {
                    p[i * k + a] = 1.0;
                }
                p
            }
        };
        let horizon = match horizon {
            None => Some(self.horizon),
            Some(0) => None,
            Some(h) => Some(h),
        };
        let uniform = Uniform;
        let builtin: Option<&dyn FleetPolicy<E>> = match policy.extract::<String>() {
            Ok(name) => match (name.as_str(), heuristic) {
                ("heuristic", Some(h)) => Some(h),
                ("uniform", _) => Some(&uniform),
                (other, _) => {
                    return Err(PyValueError::new_err(format!(
                        "policy '{other}': name \"uniform\"{}, or pass a callable",
                        if heuristic.is_some() {
                            " or \"heuristic\""
                        } else {
                            ""
                        }
                    )));
                }
            },
            Err(_) if policy.is_callable() => None,
            Err(_) => return Err(PyValueError::new_err("policy is a name or a callable")),
        };
        let driver = Watched {
            builtin,
            adapter: builtin.is_none().then(|| policy.clone().unbind()),
            stop: AtomicBool::new(false),
            error: Mutex::new(None),
            calls: AtomicUsize::new(0),
        };
        let point = DecisionPoint {
            env,
            step: self.decision,
            sample_seed: sample_seed(self.seed),
            actions,
            masks: &masks,
            probs: &probs,
        };
        let gamma = self.gamma;
        let run = || {
            let mut branches =
                Branches::new(point, &driver, horizon, gamma).stop_when(&driver.stop);
            let mut credit = vec![0.0; n];
            for (i, c) in branches.credit(truth, shapley_seed) {
                credit[i] = c;
            }
            (credit, branches.simulated, branches.simulated_decisions)
        };
        let (credit, simulated, decisions) = py.detach(run);
        if let Some(e) = driver.error.into_inner().ok().flatten() {
            return Err(e);
        }
        Ok((credit, simulated, decisions))
    }
}

/// Evaluates a scripted fleet ("heuristic", "random") of a warehouse scenario on `seeds`
/// with the freeloader detector: the Rust report as JSON text (`fleetcredit --policy ...
/// --json` writes the same fleet entry).
#[pyfunction]
#[pyo3(signature = (scenario, policy, seeds, overrides=None))]
fn evaluate_scripted(
    py: Python<'_>,
    scenario: &str,
    policy: &str,
    seeds: Vec<u64>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let experiment = warehouse(scenario, None, &self::overrides(overrides)?)?;
    if seeds.is_empty() {
        return Err(PyValueError::new_err(
            "seeds: name at least one episode seed",
        ));
    }
    let kind: ScriptedKind = policy.parse().map_err(PyValueError::new_err)?;
    let statics = Arc::new(Statics::new(experiment.scenario.clone()));
    let fleet = ScriptedPolicy::new(kind, &experiment.heuristic);
    let detector = Detector::new(&experiment.detector);
    let report = py
        .detach(|| evaluate(&statics, detector, &fleet, &seeds, false))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    serde_json::to_string(&report).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// What a sweep's runs are made under: (scenario, version, settings fingerprint).
type MadeUnder = (String, u32, String);

/// (index, module, episodes, training seed) of one run of a sweep.
type PlannedRun = (usize, String, usize, u64);

/// A sweep's plan: its runs (index, module, episodes, seed) in the order the Rust `sweep`
/// runs and writes them, its evaluation seeds, and what its runs are made under (the
/// scenario's name, version and settings fingerprint, for [`sweep_csv_runs`]). `seeds`
/// is the training seeds in the grammar of `--seeds` (`N`, `A..B`, `A..=B`); every argument
/// left out is the experiment's.
#[pyfunction]
#[pyo3(signature = (scenario, budgets=None, seeds=None, credit=None, eval_seed=None, experiment=None, overrides=None))]
#[allow(clippy::too_many_arguments)]
fn sweep_plan(
    scenario: &str,
    budgets: Option<Vec<usize>>,
    seeds: Option<String>,
    credit: Option<Vec<String>>,
    eval_seed: Option<u64>,
    experiment: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<(Vec<PlannedRun>, Vec<u64>, MadeUnder)> {
    let mut over = self::overrides(overrides)?;
    over.extend(plan_overrides(budgets, seeds, credit, eval_seed));
    let e = warehouse(scenario, experiment, &over)?;
    let cells = sweep_cells(&e.budgets, &e.training.credit, &e.seeds.to_vec());
    Ok((
        cells
            .iter()
            .enumerate()
            .map(|(k, c)| (k, c.module.to_string(), c.budget, c.seed))
            .collect(),
        e.eval_seeds(),
        {
            let of = RunsOf::new(
                &e.scenario.config,
                &e.training,
                Detector::new(&e.detector),
                &e.eval_seeds(),
            );
            (of.scenario, of.version, of.settings)
        },
    ))
}

/// The overrides of a sweep's keyword arguments.
fn plan_overrides(
    budgets: Option<Vec<usize>>,
    seeds: Option<String>,
    credit: Option<Vec<String>>,
    eval_seed: Option<u64>,
) -> Vec<Override> {
    let int = |n: u64| toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX));
    let mut o = Vec::new();
    if let Some(b) = budgets {
        let b = b.iter().map(|&n| int(n as u64)).collect();
        o.push(keyword("budgets", toml::Value::Array(b), "budgets"));
    }
    if let Some(s) = seeds {
        o.push(keyword("seeds", toml::Value::String(s), "seeds"));
    }
    if let Some(names) = credit {
        let names = names.into_iter().map(toml::Value::String).collect();
        o.push(keyword(
            "training.credit",
            toml::Value::Array(names),
            "credit",
        ));
    }
    if let Some(seed) = eval_seed {
        o.push(keyword("eval_seed", int(seed), "eval_seed"));
    }
    o
}

/// The seeds a `--seeds` text names (`N`, `A..B`, `A..=B`), as the Rust command line reads it.
#[pyfunction]
fn parse_seeds(text: &str) -> PyResult<Vec<u64>> {
    text.parse::<Seeds>()
        .map(|s| s.to_vec())
        .map_err(PyValueError::new_err)
}

/// Trains and evaluates one sweep run; returns its CSV line (with the newline), exactly as
/// the Rust `sweep` writes it.
#[pyfunction]
#[pyo3(signature = (scenario, module, budget, seed, eval_seed=None, experiment=None, overrides=None))]
#[allow(clippy::too_many_arguments)]
fn run_cell(
    py: Python<'_>,
    scenario: &str,
    module: &str,
    budget: usize,
    seed: u64,
    eval_seed: Option<u64>,
    experiment: Option<&str>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let mut over = self::overrides(overrides)?;
    over.extend(plan_overrides(
        Some(vec![budget]),
        Some(seed.to_string()),
        Some(vec![module.to_string()]),
        eval_seed,
    ));
    let e = warehouse(scenario, experiment, &over)?;
    let statics = Arc::new(Statics::new(e.scenario.clone()));
    let eval = e.eval_seeds();
    let detector = Detector::new(&e.detector);
    let module: CreditKind = e.training.credit[0];
    let (row, trained) = py
        .detach(|| sweep_cell(&statics, &e.training, detector, module, budget, seed, &eval))
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    if let Some(e) = trained.error {
        return Err(PyRuntimeError::new_err(message(&e)));
    }
    Ok(row_line(&row))
}

/// The sweep CSV's header line (without the newline).
#[pyfunction]
fn sweep_header() -> &'static str {
    SWEEP_HEADER
}

/// Opens (or creates) a sweep CSV for runs made under `made_under` (the plan's scenario,
/// version and settings fingerprint) as the Rust `sweep` does (a half row a killed run left
/// is dropped, a file that is not a sweep CSV of those runs refused) and returns the
/// (module, episodes, seed) of the runs in it.
#[pyfunction]
fn sweep_csv_runs(
    path: std::path::PathBuf,
    made_under: MadeUnder,
) -> PyResult<Vec<(String, usize, u64)>> {
    let (scenario, version, settings) = made_under;
    let of = RunsOf {
        scenario,
        version,
        settings,
    };
    let (_, rows) = SweepCsv::open_waiting(&path, &of).map_err(value_error)?;
    Ok(rows
        .iter()
        .map(|r| (r.module.to_string(), r.episodes, r.seed))
        .collect())
}

/// Appends one run's line (from [`run_cell`]) to a sweep CSV, unless that run is in it
/// already; returns whether it was appended.
#[pyfunction]
fn sweep_csv_append(path: std::path::PathBuf, line: &str) -> PyResult<bool> {
    let row = parse_row(line.trim_end()).map_err(PyValueError::new_err)?;
    let (mut csv, rows) = SweepCsv::open_waiting(
        &path,
        &RunsOf {
            scenario: row.scenario.clone(),
            version: row.version,
            settings: row.settings.clone(),
        },
    )
    .map_err(value_error)?;
    let cell = SweepCell {
        module: row.module,
        budget: row.episodes,
        seed: row.seed,
    };
    if find_run(&rows, &cell).is_some() {
        return Ok(false);
    }
    csv.append(&row).map_err(value_error)?;
    Ok(true)
}

/// `n` environments of one scenario stepped together: actions in and observations, masks,
/// rewards and done flags out as flat little-endian arrays (the Python side views them as
/// `(n_envs, n_agents, ...)` arrays), the worlds stepped in parallel with the GIL released.
///
/// Seeds: `reset(seed)` starts world `i` on episode `seed + i`; a world whose episode ends in
/// a step is reset at once to its episode seed plus `n_envs` (same-step auto-reset: the
/// observation after such a step is the new episode's first). The same seed gives the same
/// arrays on any thread count, since each world is stepped alone.
#[pyclass(module = "fleetcredit._core", name = "VecEnv")]
struct VecEnv {
    worlds: Vec<Env>,
}

#[pymethods]
impl VecEnv {
    /// `VecEnv(scenario, n_envs, overrides=None)`.
    #[new]
    #[pyo3(signature = (scenario, n_envs, overrides=None))]
    fn new(
        scenario: &str,
        n_envs: usize,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<VecEnv> {
        if n_envs == 0 || n_envs > 65_536 {
            return Err(PyValueError::new_err(format!(
                "n_envs is {n_envs}; it must be between 1 and 65536"
            )));
        }
        let first = Env::new(scenario, None, overrides)?;
        let worlds = vec![first; n_envs];
        Ok(VecEnv { worlds })
    }

    #[getter]
    fn n_envs(&self) -> usize {
        self.worlds.len()
    }
    #[getter]
    fn n_agents(&self) -> usize {
        self.worlds[0].n_agents()
    }
    #[getter]
    fn n_actions(&self) -> usize {
        self.worlds[0].n_actions()
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.worlds[0].obs_dim()
    }
    #[getter]
    fn state_dim(&self) -> usize {
        self.worlds[0].state_dim()
    }
    #[getter]
    fn noop_action(&self) -> usize {
        self.worlds[0].noop_action()
    }
    #[getter]
    fn name(&self) -> String {
        self.worlds[0].name.clone()
    }
    #[getter]
    fn version(&self) -> u32 {
        self.worlds[0].version
    }
    #[getter]
    fn kind(&self) -> &'static str {
        self.worlds[0].kind
    }
    #[getter]
    fn action_names(&self) -> Vec<&'static str> {
        self.worlds[0].action_names()
    }
    /// Each world's current episode seed.
    #[getter]
    fn seeds(&self) -> Vec<u64> {
        self.worlds.iter().map(|w| w.seed).collect()
    }

    /// Starts world `i` on episode `seed + i`.
    fn reset(&mut self, py: Python<'_>, seed: u64) -> PyResult<()> {
        let n = self.worlds.len() as u64;
        if seed.checked_add(n).is_none() {
            return Err(PyValueError::new_err(format!(
                "seed {seed} is too large for {n} worlds (seed + n_envs must fit in 64 bits)"
            )));
        }
        py.detach(|| {
            use rayon::prelude::*;
            self.worlds
                .par_iter_mut()
                .enumerate()
                .for_each(|(i, w)| w.reset(seed + i as u64));
        });
        Ok(())
    }

    /// Every world's observations: `n_envs x n_agents x obs_dim` float32.
    fn observations<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let dim = self.obs_dim();
        let n = self.n_agents();
        let mut v = vec![0f32; self.worlds.len() * n * dim];
        for (w, out) in self.worlds.iter().zip(v.chunks_mut(n * dim)) {
            on_game!(&w.game, e => {
                for i in 0..n {
                    e.observe(i, &mut out[i * dim..(i + 1) * dim]);
                }
            });
        }
        f32_bytes(py, &v)
    }

    /// Every world's available actions: `n_envs x n_agents x n_actions` uint8 (1 = available).
    fn masks<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let (n, k) = (self.n_agents(), self.n_actions());
        let mut v = vec![0u8; self.worlds.len() * n * k];
        for (w, out) in self.worlds.iter().zip(v.chunks_mut(n * k)) {
            on_game!(&w.game, e => {
                for i in 0..n {
                    let m = e.available_actions(i);
                    for a in 0..k {
                        out[i * k + a] = m.contains(a) as u8;
                    }
                }
            });
        }
        PyBytes::new(py, &v)
    }

    /// Every world's global state: `n_envs x state_dim` float32.
    fn states<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let d = self.state_dim();
        let mut v = vec![0f32; self.worlds.len() * d];
        for (w, out) in self.worlds.iter().zip(v.chunks_mut(d)) {
            on_game!(&w.game, e => e.global_state(out));
        }
        f32_bytes(py, &v)
    }

    /// One decision of every world: `actions` is `n_envs x n_agents` int64 (little-endian
    /// bytes), each available to its agent (checked for every world before any is stepped).
    /// Returns (team rewards, `n_envs` float64; done flags, `n_envs` uint8); a world that is
    /// done has already been reset to its next episode.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &[u8],
    ) -> PyResult<(Bound<'py, PyBytes>, Bound<'py, PyBytes>)> {
        let (m, n) = (self.worlds.len(), self.n_agents());
        if actions.len() != m * n * 8 {
            return Err(PyValueError::new_err(format!(
                "actions have {} bytes; expected {m} worlds x {n} agents x 8 (int64)",
                actions.len()
            )));
        }
        let joint: Vec<usize> = actions
            .chunks_exact(8)
            .map(|b| i64::from_le_bytes(b.try_into().expect("8 bytes")))
            .map(|a| usize::try_from(a).unwrap_or(usize::MAX))
            .collect();
        for (w, (world, acts)) in self.worlds.iter().zip(joint.chunks(n)).enumerate() {
            on_game!(&world.game, e => {
                for (i, &a) in acts.iter().enumerate() {
                    if a >= e.n_actions() || !e.available_actions(i).contains(a) {
                        let shown = if a == usize::MAX { "a negative index".to_string() } else { a.to_string() };
                        return Err(PyValueError::new_err(format!(
                            "world {w}, agent {i}: action {shown} is not available to it"
                        )));
                    }
                }
            });
        }
        let stride = m as u64;
        let outcomes: Vec<Result<(f64, bool), String>> = py.detach(|| {
            use rayon::prelude::*;
            self.worlds
                .par_iter_mut()
                .zip(joint.par_chunks(n))
                .map(|(w, acts)| {
                    let t = on_game!(&mut w.game, e => e.step(acts, &mut Vec::new()))
                        .map_err(|e| message(&e))?;
                    w.decision += 1;
                    if t.done {
                        let next = w.seed.wrapping_add(stride);
                        w.reset(next);
                    }
                    Ok((t.reward, t.done))
                })
                .collect()
        });
        let mut rewards = Vec::with_capacity(m * 8);
        let mut dones = Vec::with_capacity(m);
        for (w, o) in outcomes.into_iter().enumerate() {
            let (r, d) = o.map_err(|e| PyRuntimeError::new_err(format!("world {w}: {e}")))?;
            rewards.extend_from_slice(&r.to_le_bytes());
            dones.push(d as u8);
        }
        Ok((PyBytes::new(py, &rewards), PyBytes::new(py, &dones)))
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<VecEnv>()?;
    m.add_function(wrap_pyfunction!(evaluate_scripted, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_plan, m)?)?;
    m.add_function(wrap_pyfunction!(parse_seeds, m)?)?;
    m.add_function(wrap_pyfunction!(run_cell, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_header, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_csv_runs, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_csv_append, m)?)?;
    Ok(())
}
