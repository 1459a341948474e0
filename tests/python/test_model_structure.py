"""The <ModelStructure> of each model description against what the FMU computes.

What FMI 2.0 says (section 2.2.8 and fmi2ModelDescription.xsd):

- An <Unknown> of <Outputs> or <Derivatives> lists the knowns it depends on in Continuous-Time
  and Event Mode (Model Exchange) and at communication points (Co-Simulation). The knowns are
  the inputs, the continuous-time states and the independent variable (`time` here, declared
  with causality="independent"; under a finite horizon the gains, the force and, through it,
  the closed loop's accelerations depend on it). In Co-Simulation the states cannot be set, so
  there only the inputs can be perturbed, and time only by stepping, which perturbs it alone
  in a model without states (the controller). The lists are shared by both interfaces.
- An <Unknown> of <InitialUnknowns> lists the knowns it depends on in Initialization Mode. The
  knowns are the inputs, the variables with initial="exact" (the parameters, the state outputs
  and the *_start parameters here) and the independent variable (the start time).
- dependencies="" means "depends on no known". A missing attribute means "depends on every
  known". The entries are 1-based ScalarVariable indices, smallest first.
- dependenciesKind, if present, has one entry per dependency. Outputs and Derivatives allow
  dependent, constant, fixed, tunable and discrete; InitialUnknowns only dependent and constant.

The numerical check perturbs each known in turn, in the FMI state its list is about, and
compares every unknown with an unperturbed instance (time: by fmi2SetupExperiment's startTime
for the initial unknowns, by fmi2SetTime in Model Exchange, by a step of the controller in
Co-Simulation). An unknown that changes must list that
known: nothing may be missing. Every listed dependency must change its unknown at one of the
operating points at least: nothing may be spurious. The operating points are chosen so that each
structural dependency shows: frictions on, a finite horizon with a terminal weight, and states
and inputs away from zero. fmi2GetDirectionalDerivative must agree with both: a non-zero partial
only where a dependency is listed, and equal to a central difference of the FMU's own values;
after initialization for the outputs and state derivatives (in both interfaces), in
Initialization Mode for the initial unknowns by every known there, parameters included (the
LQR gain's grid parameters, in which it is piecewise, must be refused). Directional derivatives
are of Real variables only (the swing-up's `mode` is an Integer), and they hold the discrete part
(FMI 2.0, 2.1.9: the non-Real variables are in v_rest): where the swing-up's pump sign switches
at the point itself (hanging at rest), the difference is taken on the side where it is held.
"""

from ctypes import c_double

import pytest

from fmpy.fmi1 import FMICallException

from fmu_helpers import MODELS, Instance

ME, CS = "ModelExchange", "CoSimulation"
LISTS = ("outputs", "derivatives", "initialUnknowns")
KINDS = {
    "outputs": {"dependent", "constant", "fixed", "tunable", "discrete"},
    "derivatives": {"dependent", "constant", "fixed", "tunable", "discrete"},
    "initialUnknowns": {"dependent", "constant"},
}

# Set before initialization. The plant's initial state goes through its *_start parameters,
# which set the state too.
FRICTION = {"b": 0.3, "c": 0.05}
FINITE_HORIZON = {"horizon": 1.5, "terminal_weight": 2.0, "h_riccati": 0.01}
START = {"x_start": 0.2, "x_dot_start": -0.5, "theta_start": 0.4, "theta_dot_start": -0.3}
# Each model is probed at its start values ({}); the cart-pole FMUs at a second point too.
OPERATING_POINTS = {
    "InvertedPendulum": [{}, {**FRICTION, **START, "F": 1.5}],
    "LqrController": [
        {},
        {**FRICTION, **FINITE_HORIZON, "x": 0.1, "x_dot": -0.2, "theta": 0.05, "theta_dot": 0.1, "x_ref": 0.3},
    ],
    "InvertedPendulumLqr": [{}, {**FRICTION, **FINITE_HORIZON, **START, "F_disturbance": 0.5, "x_ref": 0.3}],
    # The swing-up's dependencies show in different modes: swinging just outside theta_catch (so
    # that bumping it catches), balancing just inside (so that bumping theta releases), the
    # energy term saturated (a_max), the force clamped (F_max).
    "SwingUpController": [
        {**FRICTION, **{"x": 0.1, "x_dot": -0.2, "theta": 0.31, "theta_dot": 0.5, "x_ref": 0.3}},
        {**FRICTION, **{"x": 0.1, "x_dot": -0.2, "theta": 0.28, "theta_dot": 0.2, "x_ref": 0.3}},
        {**FRICTION, **{"x": 0.1, "x_dot": -0.2, "theta": 2.5, "theta_dot": 1.0, "a_max": 0.5}},
        {"theta": 2.5, "theta_dot": 1.0, "F_max": 0.05},
    ],
    "InvertedPendulumSwingUp": [
        {},
        {**FRICTION, **START, "theta_start": 0.31, "theta_dot_start": 0.5, "F_disturbance": 0.5, "x_ref": 0.3},
        {**FRICTION, **START, "theta_start": 0.28, "F_disturbance": 0.5, "x_ref": 0.3},
        {**FRICTION, **START, "theta_start": 2.5, "theta_dot_start": 1.0, "a_max": 0.5},
        {"F_max": 0.05},
    ],
}
# After initialization the unknowns are read at this time (inside the finite horizon, and between
# two grid points of the gain table, where its interpolation has a slope: the central differences
# in time stay within one cell).
T_AFTER = 0.10123456789


def bump(value):
    """A perturbation that keeps every parameter valid (positive stays positive)."""
    return value + (0.1 * abs(value) if value != 0 else 0.1)


def index_of(md):
    return {v.name: i + 1 for i, v in enumerate(md.modelVariables)}


def states(md):
    """The continuous states in the order of <Derivatives>, the order of the state vector."""
    return [d.variable.derivative.name for d in md.derivatives]


def independent(md):
    """The independent variable (time) as a list: [] if none is declared."""
    return [v.name for v in md.modelVariables if v.causality == "independent"]


def knowns(md, list_name, interface=ME):
    """The knowns of a list (in Co-Simulation, those fmi2SetReal can perturb: no states, no time)."""
    if list_name == "initialUnknowns":
        return [v.name for v in md.modelVariables
                if v.causality == "input" or v.initial == "exact"] + independent(md)
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    return inputs + (states(md) + independent(md) if interface == ME else [])


def declared(md, list_name):
    """{unknown: [known, ...]} as the model description lists it."""
    return {u.variable.name: [d.name for d in u.dependencies] for u in getattr(md, list_name)}


class Probe(Instance):
    """One instance of an FMU in either interface, with the knowns set as its state allows."""

    def __init__(self, fmu, interface, start_time=0.0):
        super().__init__(fmu, instance_name="structure", model_exchange=interface == ME)
        self.fmu = self.slave  # an FMU2Model in Model Exchange
        self.interface = interface
        self.running = False  # after initialization (Continuous-Time Mode, or past a step)
        self.fmu.setupExperiment(startTime=start_time)

    def values(self, names):
        return dict(zip(names, self.get(*names)))

    def set_known(self, name, value):
        """An input or initial="exact" variable by fmi2SetReal; after initialization in Model
        Exchange, a state through fmi2SetContinuousStates and time through fmi2SetTime."""
        order = states(self.md)
        if self.interface == ME and self.running and name in independent(self.md):
            self.fmu.setTime(value)
        elif self.interface == ME and self.running and name in order:
            x = (c_double * len(order))()
            self.fmu.getContinuousStates(x, len(order))
            x[order.index(name)] = value
            self.fmu.setContinuousStates(x, len(order))
        else:
            self.set(**{name: value})

    def partial(self, unknown, known):
        return self.fmu.getDirectionalDerivative([self.vr[unknown]], [self.vr[known]], [1.0])[0]

    def run(self):
        """Initialization Mode, then Continuous-Time Mode at T_AFTER (ME) or one step to it (CS)."""
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        if self.interface == ME:
            self.fmu.newDiscreteStates()
            self.fmu.enterContinuousTimeMode()
            self.fmu.setTime(T_AFTER)
        else:
            self.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=T_AFTER)
        self.running = True


def changed(before, after):
    """The unknowns whose value differs (the FMU is deterministic: any difference is a dependency)."""
    return {name for name in before if after[name] != before[name]}


class Observed:
    """The dependencies seen numerically, and the ones missing from the model description."""

    def __init__(self, md, list_names):
        self.declared = {}
        for list_name in list_names:
            for unknown, deps in declared(md, list_name).items():
                self.declared[unknown] = set(deps)
        self.seen = set()
        self.undeclared = {}

    def record(self, where, known, unknowns):
        for unknown in unknowns:
            self.seen.add((unknown, known))
            if known not in self.declared[unknown]:
                self.undeclared.setdefault((unknown, known), where)

    def problems(self):
        """The missing dependencies (changed, not declared) and the spurious ones (declared,
        never changed), one line each."""
        missing = [f"missing: {unknown} changes with {known} ({where}) but does not declare it"
                   for (unknown, known), where in sorted(self.undeclared.items())]
        spurious = [f"spurious: {unknown} declares {known} but never changes with it"
                    for unknown, deps in self.declared.items() for known in sorted(deps)
                    if (unknown, known) not in self.seen]
        return missing + spurious


def check_partials(p, where, known, unknowns, observed, plus, minus, step):
    """fmi2GetDirectionalDerivative against the declared dependencies and the difference
    (plus - minus) / step of the FMU's own values: the problems found, one line each."""
    problems = []
    for unknown in unknowns:
        partial = p.partial(unknown, known)
        difference = (plus[unknown] - minus[unknown]) / step
        if partial != 0 and known not in observed.declared[unknown]:
            problems.append(f"{where}: d{unknown}/d{known} = {partial} undeclared")
        if abs(partial - difference) > 1e-6 * (1 + abs(partial)):
            problems.append(f"{where}: d{unknown}/d{known} = {partial}, difference {difference}")
    return problems


@pytest.mark.parametrize("model", MODELS)
def test_the_lists_follow_the_standard(all_fmus, model):
    """Every unknown the standard requires, in index order, each with a sorted, explicit list of
    knowns of its list (no missing attribute, which would mean "every known")."""
    md = all_fmus[model].md
    index = index_of(md)
    derivative_names = [v.name for v in md.modelVariables if v.derivative is not None]
    assert [u.variable.name for u in md.outputs] == [v.name for v in md.modelVariables if v.causality == "output"]
    assert [u.variable.name for u in md.derivatives] == derivative_names
    initial = [v.name for v in md.modelVariables
               if (v.causality == "output" and v.initial in ("approx", "calculated"))
               or v.causality == "calculatedParameter"
               or ((v.name in derivative_names or v.name in states(md)) and v.initial in ("approx", "calculated"))]
    assert [u.variable.name for u in md.initialUnknowns] == initial
    for list_name in LISTS:
        allowed = set(knowns(md, list_name))
        for u in getattr(md, list_name):
            name = u.variable.name
            assert u.dependencies is not None, f"{list_name}: {name} has no dependencies attribute"
            indices = [index[d.name] for d in u.dependencies]
            assert indices == sorted(set(indices)), f"{list_name}: {name}: {indices} not sorted and unique"
            strangers = [d.name for d in u.dependencies if d.name not in allowed]
            assert not strangers, f"{list_name}: {name} lists {strangers}, which are not knowns there"
            if u.dependenciesKind is not None:
                assert len(u.dependenciesKind) == len(u.dependencies), (list_name, name)
                assert set(u.dependenciesKind) <= KINDS[list_name], (list_name, name, u.dependenciesKind)


@pytest.mark.parametrize("model", MODELS)
def test_initial_unknowns_depend_on_exactly_the_declared_knowns(all_fmus, model):
    """In Initialization Mode: set the operating point before it, one perturbed known in it
    (each in a fresh instance, since a *_start parameter also sets its state), and compare."""
    fmu = all_fmus[model]
    md = fmu.md
    unknowns = [u.variable.name for u in md.initialUnknowns]
    observed = Observed(md, ["initialUnknowns"])

    def initial_values(interface, point, perturbed=None):
        # time, the start time in Initialization Mode, is given by fmi2SetupExperiment.
        start_time = perturbed[1] if perturbed is not None and perturbed[0] in independent(md) else 0.0
        with Probe(fmu, interface, start_time=start_time) as p:
            p.set(**point)
            p.fmu.enterInitializationMode()
            if perturbed is not None and perturbed[0] not in independent(md):
                p.set_known(*perturbed)
            return p.values(unknowns)

    partial_problems = []
    for interface in (CS, ME):
        for n, point in enumerate(OPERATING_POINTS.get(model, [{}])):
            where = f"{interface}, point {n}"
            base = initial_values(interface, point)
            with Probe(fmu, interface) as p:
                p.set(**point)
                p.fmu.enterInitializationMode()
                start = p.values(knowns(md, "initialUnknowns"))
            for known, value in start.items():
                after = initial_values(interface, point, (known, bump(value)))
                observed.record(where, known, changed(base, after))
                at = lambda v: initial_values(interface, point, (known, v))  # noqa: E731
                partial_problems += check_initial_partials(
                    fmu, interface, point, known, value, at, observed, f"{where}, Initialization Mode")
    problems = observed.problems() + partial_problems
    assert not problems, "\n".join(problems)


def piecewise(md, point, known):
    """Whether the LQR gain is piecewise in `known` at `point` (no derivative: refused)."""
    finite_horizon = point.get("horizon", 0.0) > 0
    has_gain = any(v.name == "horizon" for v in md.modelVariables)
    return has_gain and (known == "horizon" or (known == "h_riccati" and finite_horizon))


def real(md, names):
    """The Real variables among `names`: those fmi2GetDirectionalDerivative is about."""
    reals = {v.name for v in md.modelVariables if v.type == "Real"}
    return [name for name in names if name in reals]


def difference_side(md, point, known, value):
    """The side of `value` on which to difference by `known` (None: both). A parameter at 0
    (rule ">= 0"): above. The swing-up plant at its start, hanging at rest, swings with the sign
    of theta_dot cos(theta) held at +1 (theta_dot cos(theta) = 0 there, and the start rule gives
    +1): its initial unknowns jump with theta_dot's sign, and the derivative served is the held
    branch's, on the side theta_dot < 0 (where theta_dot cos(theta) > 0)."""
    moved = {"theta", "theta_dot", "theta_start", "theta_dot_start"} & set(point)
    hanging_at_rest = md.modelName == "InvertedPendulumSwingUp" and not moved
    if hanging_at_rest and known in ("theta_dot", "theta_dot_start"):
        return -1
    parameter = any(v.name == known and v.causality == "parameter" for v in md.modelVariables)
    return 1 if value == 0 and parameter else None


def check_initial_partials(fmu, interface, point, known, value, at, observed, where):
    """Initialization Mode: fmi2GetDirectionalDerivative of every initial unknown by `known`
    against the declared dependencies and a difference of the initial values `at(v)` with the
    known set to v (central; one-sided of second order on the side difference_side gives); a
    piecewise known must be refused. The problems found, one line each."""
    md = fmu.md
    unknowns = real(md, [u.variable.name for u in md.initialUnknowns])
    with Probe(fmu, interface) as p:
        p.set(**point)
        p.fmu.enterInitializationMode()
        call = lambda: p.fmu.getDirectionalDerivative(  # noqa: E731
            [p.vr[u] for u in unknowns], [p.vr[known]], [1.0])
        if piecewise(md, point, known):
            with pytest.raises(FMICallException):
                call()
            return []
        partials = dict(zip(unknowns, call()))
    eps = 1e-6 * max(1.0, abs(value))
    side = difference_side(md, point, known, value)
    if side is not None:
        e = side * eps
        zero, one, two = at(value), at(value + e), at(value + 2 * e)
        difference = {u: (4 * one[u] - two[u] - 3 * zero[u]) / (2 * e) for u in unknowns}
    else:
        plus, minus = at(value + eps), at(value - eps)
        difference = {u: (plus[u] - minus[u]) / (2 * eps) for u in unknowns}
    problems = []
    for unknown in unknowns:
        partial = partials[unknown]
        if partial != 0 and known not in observed.declared[unknown]:
            problems.append(f"{where}: d{unknown}/d{known} = {partial} undeclared")
        if abs(partial - difference[unknown]) > 1e-6 * (1 + abs(partial)):
            problems.append(f"{where}: d{unknown}/d{known} = {partial}, difference {difference[unknown]}")
    return problems


@pytest.mark.parametrize("model", MODELS)
def test_outputs_and_derivatives_depend_on_exactly_the_declared_knowns(all_fmus, model):
    """After initialization: perturb each input (and in Model Exchange each state), read every
    output and state derivative, restore the known and check the values come back; cross-check
    fmi2GetDirectionalDerivative against the dependencies and a central difference."""
    fmu = all_fmus[model]
    md = fmu.md
    unknowns = [u.variable.name for u in md.outputs] + [u.variable.name for u in md.derivatives]
    observed = Observed(md, ["outputs", "derivatives"])
    partial_problems = []
    for interface in (CS, ME):
        # fmi2GetDirectionalDerivative's unknowns: the outputs and the state derivatives, in
        # Co-Simulation step mode too.
        with_partials = real(md, unknowns)
        for n, point in enumerate(OPERATING_POINTS.get(model, [{}])):
            where = f"{interface}, point {n}"
            with Probe(fmu, interface) as p:
                p.set(**point)
                p.run()
                base = p.values(unknowns)
                for known in knowns(md, "outputs", interface):
                    value = p.get1(known)
                    p.set_known(known, bump(value))
                    observed.record(where, known, changed(base, p.values(unknowns)))
                    eps = 1e-6 * max(1.0, abs(value))
                    p.set_known(known, value + eps)
                    plus = p.values(with_partials)
                    p.set_known(known, value - eps)
                    minus = p.values(with_partials)
                    p.set_known(known, value)
                    assert p.values(unknowns) == base, f"{where}: restoring {known} did not restore the unknowns"
                    partial_problems += check_partials(p, where, known, with_partials, observed, plus, minus, 2 * eps)
                if interface == CS and not states(md):
                    # Time alone, perturbed by a step (nothing else moves in a model without
                    # states), then back with the FMU state taken before it.
                    for name in independent(md):
                        saved = p.fmu.getFMUstate()
                        p.fmu.doStep(currentCommunicationPoint=T_AFTER, communicationStepSize=0.01)
                        observed.record(where, name, changed(base, p.values(unknowns)))
                        p.fmu.setFMUstate(saved)
                        eps = 1e-6
                        p.fmu.doStep(currentCommunicationPoint=T_AFTER, communicationStepSize=eps)
                        later = p.values(with_partials)
                        p.fmu.setFMUstate(saved)
                        p.fmu.freeFMUstate(saved)
                        assert p.values(unknowns) == base, f"{where}: restoring the FMU state did not restore the unknowns"
                        # Forward differences: the gain table is linear within its cell.
                        partial_problems += check_partials(p, where, name, with_partials, observed, later, base, eps)
    problems = observed.problems() + partial_problems
    assert not problems, "\n".join(problems)
