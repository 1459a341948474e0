<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Counter" guid="{counter-1}" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Counter" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.25"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" causality="parameter" variability="fixed" initial="exact"><Real start="2"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="0" causality="output" variability="discrete" initial="exact"><Integer start="0"/></ScalarVariable>
    <ScalarVariable name="even" valueReference="0" causality="output" variability="discrete" initial="exact"><Boolean start="true"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fail_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Integer start="-1"/></ScalarVariable>
    <ScalarVariable name="increment" valueReference="2" causality="input" variability="discrete"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="hold" valueReference="1" causality="input" variability="discrete"><Boolean start="false"/></ScalarVariable>
    <ScalarVariable name="fatal" valueReference="2" causality="parameter" variability="fixed" initial="exact"><Boolean start="false"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2"/><Unknown index="3"/><Unknown index="4"/></Outputs>
  </ModelStructure>
</fmiModelDescription>
