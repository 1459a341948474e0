<?xml version="1.0" encoding="UTF-8"?>
<!-- A model for the library's own tests, never shipped: a ball bouncing on the floor, the
     generic paths of the FMI layer that the pendulum FMUs do not take (an event indicator,
     discrete states, Integer, Boolean and String variables, a nominal other than 1). -->
<fmiModelDescription
  fmiVersion="2.0"
  modelName="BouncingBall"
  guid="@GUID@"
  description="A ball falling under gravity, bouncing on the floor h = 0 with restitution e."
  generationTool="pendulum-fmu"
  variableNamingConvention="flat"
  numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="BouncingBall" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <CoSimulation modelIdentifier="BouncingBall" canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>
  <LogCategories>
    <Category name="logStatusWarning"/>
    <Category name="logStatusDiscard"/>
    <Category name="logStatusError"/>
    <Category name="logStatusFatal"/>
    <Category name="logCalls"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stopTime="3" stepSize="0.01"/>
  <ModelVariables>
    <!-- 1 --><ScalarVariable name="h" valueReference="0" causality="output" variability="continuous" initial="exact" description="Height above the floor"><Real unit="m" start="1" nominal="2"/></ScalarVariable>
    <!-- 2 --><ScalarVariable name="der(h)" valueReference="1" causality="local" variability="continuous" initial="calculated" description="Vertical velocity"><Real unit="m/s" derivative="1"/></ScalarVariable>
    <!-- 3 --><ScalarVariable name="v" valueReference="2" causality="output" variability="continuous" initial="exact" description="Vertical velocity"><Real unit="m/s" start="0"/></ScalarVariable>
    <!-- 4 --><ScalarVariable name="der(v)" valueReference="3" causality="local" variability="continuous" initial="calculated" description="Vertical acceleration"><Real unit="m/s2" derivative="3"/></ScalarVariable>
    <!-- 5 --><ScalarVariable name="g" valueReference="4" causality="parameter" variability="fixed" initial="exact" description="Gravitational acceleration"><Real unit="m/s2" start="10"/></ScalarVariable>
    <!-- 6 --><ScalarVariable name="e" valueReference="5" causality="parameter" variability="tunable" initial="exact" description="Coefficient of restitution"><Real start="0.5"/></ScalarVariable>
    <!-- 7 --><ScalarVariable name="step" valueReference="6" causality="parameter" variability="fixed" initial="exact" description="Co-Simulation's internal step"><Real unit="s" start="0.0001"/></ScalarVariable>
    <!-- 8 --><ScalarVariable name="bounces" valueReference="7" causality="output" variability="discrete" initial="exact" description="Bounces so far"><Integer start="0"/></ScalarVariable>
    <!-- 9 --><ScalarVariable name="max_bounces" valueReference="8" causality="parameter" variability="fixed" initial="exact" description="After this many bounces the ball rests"><Integer start="3"/></ScalarVariable>
    <!-- 10 --><ScalarVariable name="frozen" valueReference="9" causality="input" variability="discrete" description="While true the ball does not move"><Boolean start="false"/></ScalarVariable>
    <!-- 11 --><ScalarVariable name="resting" valueReference="10" causality="output" variability="discrete" initial="exact" description="The ball rests on the floor"><Boolean start="false"/></ScalarVariable>
    <!-- 12 --><ScalarVariable name="label" valueReference="11" causality="parameter" variability="tunable" initial="exact" description="A name for the ball"><String start="ball"/></ScalarVariable>
    <!-- 13 --><ScalarVariable name="time" valueReference="12" causality="independent" variability="continuous"><Real unit="s"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="1"/>
      <Unknown index="3"/>
      <Unknown index="8"/>
      <Unknown index="11"/>
    </Outputs>
    <Derivatives>
      <Unknown index="2"/>
      <Unknown index="4"/>
    </Derivatives>
  </ModelStructure>
</fmiModelDescription>
