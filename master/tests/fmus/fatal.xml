<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="fatal" guid="{fatal-c-fmu}" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="fatal" canHandleVariableCommunicationStepSize="true"/>
  <LogCategories><Category name="logStatusFatal"/></LogCategories>
  <ModelVariables>
    <ScalarVariable name="t" valueReference="0" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="fatal_at" valueReference="1" causality="parameter" variability="fixed" initial="exact"><Real start="1e300"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/></Outputs></ModelStructure>
</fmiModelDescription>
