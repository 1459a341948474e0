<?xml version="1.0" encoding="UTF-8"?>
<!-- Source of truth for the InvertedPendulumLqr FMU. build.rs derives the value references, the start
     values and the GUID from this file. The packaged copy has no comments; its guid placeholder is
     replaced by a hash of the comment-free text, and generationDateAndTime by the build's
     reproducible time (SOURCE_DATE_EPOCH, else the commit's). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="InvertedPendulumLqr"
  guid="@GUID@"
  description="The paper's closed loop: the nonlinear cart-pole balanced by LQR state feedback. theta = 0 is upright. Co-Simulation integrates it with fixed-step explicit midpoint RK2 (step h), the feedback evaluated at every stage; in Model Exchange the importer's solver does."
  author="pendulum-fmu"
  version="0.1.0"
  license="MIT"
  generationTool="pendulum-fmu"
  generationDateAndTime="@GENERATION_DATE_AND_TIME@"
  variableNamingConvention="flat"
  numberOfEventIndicators="0">

  <ModelExchange
    modelIdentifier="InvertedPendulumLqr"
    needsExecutionTool="false"
    completedIntegratorStepNotNeeded="true"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <CoSimulation
    modelIdentifier="InvertedPendulumLqr"
    needsExecutionTool="false"
    canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false"
    maxOutputDerivativeOrder="0"
    canRunAsynchronuously="false"
    canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true"
    canGetAndSetFMUstate="true"
    canSerializeFMUstate="true"
    providesDirectionalDerivative="true"/>

  <UnitDefinitions>
    <Unit name="kg"><BaseUnit kg="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="rad"><BaseUnit rad="1"/><DisplayUnit name="deg" factor="57.29577951308232"/></Unit>
    <Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>
    <Unit name="J"><BaseUnit kg="1" m="2" s="-2"/></Unit>
    <Unit name="m/s"><BaseUnit m="1" s="-1"/></Unit>
    <Unit name="rad/s"><BaseUnit rad="1" s="-1"/><DisplayUnit name="deg/s" factor="57.29577951308232"/></Unit>
    <Unit name="m/s2"><BaseUnit m="1" s="-2"/></Unit>
    <Unit name="rad/s2"><BaseUnit rad="1" s="-2"/><DisplayUnit name="deg/s2" factor="57.29577951308232"/></Unit>
    <Unit name="kg.m2"><BaseUnit kg="1" m="2"/></Unit>
    <Unit name="N.s/m"><BaseUnit kg="1" s="-1"/></Unit>
    <Unit name="N.m.s/rad"><BaseUnit kg="1" m="2" s="-1" rad="-1"/></Unit>
    <Unit name="N/m"><BaseUnit kg="1" s="-2"/></Unit>
    <Unit name="N/rad"><BaseUnit kg="1" m="1" s="-2" rad="-1"/></Unit>
    <Unit name="N.s/rad"><BaseUnit kg="1" m="1" s="-1" rad="-1"/></Unit>
  </UnitDefinitions>

  <LogCategories>
    <Category name="logStatusWarning" description="Warnings"/>
    <Category name="logStatusDiscard" description="Discarded steps (a state stopped being finite)"/>
    <Category name="logStatusError" description="Errors: invalid arguments, calls out of order, invalid parameters"/>
    <Category name="logStatusFatal" description="Fatal errors"/>
    <Category name="logCalls" description="A trace of every FMI call (debug)"/>
  </LogCategories>

  <!-- tolerance: what Model Exchange needs to agree with Co-Simulation (fixed-step RK2,
       h = 0.001 s) on the default experiment; tests/python/test_model_description_metadata.py
       measures it (fmpy's fallback without one, 1e-5, ends the plant's open-loop swing at
       theta(10) = 0.400 against Co-Simulation's 0.275). -->
  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.01" tolerance="1e-8"/>

  <!-- FMI's min is inclusive: min="0" admits 0. The parameters named here must be greater than
       their min (M > 0): the FMU refuses the min itself too. -->
  <VendorAnnotations>
    <Tool name="pendulum-fmu">
      <ExclusiveMin variables="M m l g h r h_riccati"/>
    </Tool>
  </VendorAnnotations>

  <ModelVariables>
    <!-- 1 --><ScalarVariable name="M" valueReference="0" causality="parameter" variability="fixed" initial="exact" description="Cart mass"><Real unit="kg" start="0.5" min="0"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="m" valueReference="1" causality="parameter" variability="fixed" initial="exact" description="Pendulum mass"><Real unit="kg" start="0.2" min="0"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="l" valueReference="2" causality="parameter" variability="fixed" initial="exact" description="Distance from the pivot to the pendulum's centre of mass"><Real unit="m" start="0.3" min="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="I" valueReference="3" causality="parameter" variability="fixed" initial="exact" description="Moment of inertia of the pendulum about its centre of mass"><Real unit="kg.m2" start="0.006" min="0"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Gravitational acceleration"><Real unit="m/s2" start="10" min="0"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="c" valueReference="5" causality="parameter" variability="fixed" initial="exact" description="Rotational friction at the pivot"><Real unit="N.m.s/rad" start="0" min="0"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="b" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Viscous friction of the cart"><Real unit="N.s/m" start="0" min="0"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="h" valueReference="7" causality="parameter" variability="fixed" initial="exact" description="Co-Simulation's internal RK2 step; a communication step H takes ceil(H/h) equal substeps (Model Exchange does not use it)"><Real unit="s" start="0.001" min="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="q_x" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="LQR state weight on x (diagonal of Q)"><Real start="1" min="0"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="q_x_dot" valueReference="9" causality="parameter" variability="fixed" initial="exact" description="LQR state weight on x_dot (diagonal of Q)"><Real start="1" min="0"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="q_theta" valueReference="10" causality="parameter" variability="fixed" initial="exact" description="LQR state weight on theta (diagonal of Q)"><Real start="1" min="0"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="q_theta_dot" valueReference="11" causality="parameter" variability="fixed" initial="exact" description="LQR state weight on theta_dot (diagonal of Q)"><Real start="1" min="0"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="r" valueReference="12" causality="parameter" variability="fixed" initial="exact" description="LQR input weight R"><Real start="1" min="0"/></ScalarVariable>
    <!-- 14 --><ScalarVariable name="horizon" valueReference="13" causality="parameter" variability="fixed" initial="exact" description="0: infinite-horizon LQR (algebraic Riccati equation); > 0: the paper's finite horizon from the start time"><Real unit="s" start="0" min="0"/></ScalarVariable>
    <!-- 15 --><ScalarVariable name="terminal_weight" valueReference="14" causality="parameter" variability="fixed" initial="exact" description="Finite horizon only: P(T) = terminal_weight * Q (0 is the paper's K(T) = 0)"><Real start="0" min="0"/></ScalarVariable>
    <!-- 16 --><ScalarVariable name="h_riccati" valueReference="15" causality="parameter" variability="fixed" initial="exact" description="Finite horizon only: step of the backward RK2 Riccati sweep (sub-stepped automatically when too coarse)"><Real unit="s" start="0.001" min="0"/></ScalarVariable>
    <!-- 17 --><ScalarVariable name="F_disturbance" valueReference="16" causality="input" variability="continuous" description="Disturbance force on the cart; the cart feels F + F_disturbance"><Real unit="N" start="0"/></ScalarVariable>
    <!-- 18 --><ScalarVariable name="x_ref" valueReference="17" causality="input" variability="continuous" description="Cart position reference"><Real unit="m" start="0"/></ScalarVariable>
    <!-- 19 --><ScalarVariable name="x" valueReference="18" causality="output" variability="continuous" initial="exact" description="Cart position"><Real unit="m" start="-2" nominal="1"/></ScalarVariable>
    <!-- 20 --><ScalarVariable name="x_dot" valueReference="19" causality="output" variability="continuous" initial="exact" description="Cart velocity"><Real unit="m/s" start="2" nominal="1"/></ScalarVariable>
    <!-- 21 --><ScalarVariable name="theta" valueReference="20" causality="output" variability="continuous" initial="exact" description="Pendulum angle from upright, positive toward +x"><Real unit="rad" start="1" nominal="1" displayUnit="deg"/></ScalarVariable>
    <!-- 22 --><ScalarVariable name="theta_dot" valueReference="21" causality="output" variability="continuous" initial="exact" description="Pendulum angular velocity"><Real unit="rad/s" start="0" nominal="10" displayUnit="deg/s"/></ScalarVariable>
    <!-- 23 --><ScalarVariable name="F" valueReference="22" causality="output" variability="continuous" initial="calculated" description="Control force -K(t) (w - w_ref), evaluated at every RK2 stage"><Real unit="N"/></ScalarVariable>
    <!-- 24 --><ScalarVariable name="E" valueReference="23" causality="output" variability="continuous" initial="calculated" description="Total mechanical energy (kinetic + potential, zero level at the pivot)"><Real unit="J"/></ScalarVariable>
    <!-- 25 --><ScalarVariable name="K_x" valueReference="24" causality="output" variability="continuous" initial="calculated" description="Current LQR gain on x (F = -K (w - w_ref))"><Real unit="N/m"/></ScalarVariable>
    <!-- 26 --><ScalarVariable name="K_x_dot" valueReference="25" causality="output" variability="continuous" initial="calculated" description="Current LQR gain on x_dot"><Real unit="N.s/m"/></ScalarVariable>
    <!-- 27 --><ScalarVariable name="K_theta" valueReference="26" causality="output" variability="continuous" initial="calculated" description="Current LQR gain on theta"><Real unit="N/rad"/></ScalarVariable>
    <!-- 28 --><ScalarVariable name="K_theta_dot" valueReference="27" causality="output" variability="continuous" initial="calculated" description="Current LQR gain on theta_dot"><Real unit="N.s/rad"/></ScalarVariable>
    <!-- 29 --><ScalarVariable name="der(x)" valueReference="28" causality="local" variability="continuous" initial="calculated" description="Cart velocity (derivative of x)"><Real unit="m/s" derivative="19"/></ScalarVariable>
    <!-- 30 --><ScalarVariable name="der(x_dot)" valueReference="29" causality="local" variability="continuous" initial="calculated" description="Cart acceleration (derivative of x_dot)"><Real unit="m/s2" derivative="20"/></ScalarVariable>
    <!-- 31 --><ScalarVariable name="der(theta)" valueReference="30" causality="local" variability="continuous" initial="calculated" description="Pendulum angular velocity (derivative of theta)"><Real unit="rad/s" derivative="21" displayUnit="deg/s"/></ScalarVariable>
    <!-- 32 --><ScalarVariable name="der(theta_dot)" valueReference="31" causality="local" variability="continuous" initial="calculated" description="Pendulum angular acceleration (derivative of theta_dot)"><Real unit="rad/s2" derivative="22"/></ScalarVariable>
    <!-- 33 --><ScalarVariable name="x_start" valueReference="32" causality="parameter" variability="fixed" initial="exact" description="Initial value of x: setting it sets x (fixed parameter; the output x may also be set directly, the last value set wins)"><Real unit="m" start="-2"/></ScalarVariable>
    <!-- 34 --><ScalarVariable name="x_dot_start" valueReference="33" causality="parameter" variability="fixed" initial="exact" description="Initial value of x_dot: setting it sets x_dot (fixed parameter; the output x_dot may also be set directly, the last value set wins)"><Real unit="m/s" start="2"/></ScalarVariable>
    <!-- 35 --><ScalarVariable name="theta_start" valueReference="34" causality="parameter" variability="fixed" initial="exact" description="Initial value of theta: setting it sets theta (fixed parameter; the output theta may also be set directly, the last value set wins)"><Real unit="rad" start="1" displayUnit="deg"/></ScalarVariable>
    <!-- 36 --><ScalarVariable name="theta_dot_start" valueReference="35" causality="parameter" variability="fixed" initial="exact" description="Initial value of theta_dot: setting it sets theta_dot (fixed parameter; the output theta_dot may also be set directly, the last value set wins)"><Real unit="rad/s" start="0" displayUnit="deg/s"/></ScalarVariable>
    <!-- 37 --><ScalarVariable name="time" valueReference="36" causality="independent" variability="continuous" description="Simulation time (the independent variable)"><Real unit="s"/></ScalarVariable>
  </ModelVariables>

  <ModelStructure>
    <!-- dependencies: 1-based ScalarVariable indices, smallest first (FMI 2.0, 2.2.8).
         Outputs, Derivatives: the knowns are the inputs, the continuous states and the
         independent variable time; parameters are not knowns there. InitialUnknowns: the knowns
         are the inputs, every variable with initial="exact" (parameters, state outputs, *_start
         parameters) and time (the start time).
         tests/python/test_model_structure.py checks every list against the FMU. -->
    <Outputs>
      <Unknown index="19" dependencies="19"/>
      <Unknown index="20" dependencies="20"/>
      <Unknown index="21" dependencies="21"/>
      <Unknown index="22" dependencies="22"/>
      <Unknown index="23" dependencies="18 19 20 21 22 37"/>
      <Unknown index="24" dependencies="20 21 22"/>
      <Unknown index="25" dependencies="37"/>
      <Unknown index="26" dependencies="37"/>
      <Unknown index="27" dependencies="37"/>
      <Unknown index="28" dependencies="37"/>
    </Outputs>
    <Derivatives>
      <Unknown index="29" dependencies="20"/>
      <Unknown index="30" dependencies="17 18 19 20 21 22 37"/>
      <Unknown index="31" dependencies="22"/>
      <Unknown index="32" dependencies="17 18 19 20 21 22 37"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="23" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16 18 19 20 21 22 33 34 35 36"/>
      <Unknown index="24" dependencies="1 2 3 4 5 20 21 22 34 35 36"/>
      <Unknown index="25" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16"/>
      <Unknown index="26" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16"/>
      <Unknown index="27" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16"/>
      <Unknown index="28" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16"/>
      <Unknown index="29" dependencies="20 34"/>
      <Unknown index="30" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16 17 18 19 20 21 22 33 34 35 36"/>
      <Unknown index="31" dependencies="22 36"/>
      <Unknown index="32" dependencies="1 2 3 4 5 6 7 9 10 11 12 13 14 15 16 17 18 19 20 21 22 33 34 35 36"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
