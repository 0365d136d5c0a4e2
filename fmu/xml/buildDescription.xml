<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="ArticulatedTractorTrailer" description="compile these C99 sources into a shared library with the FMI 3 headers">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/>
      <SourceFile name="instance.c"/>
      <SourceFile name="snapshot.c"/>
      <SourceFile name="fmi3.c"/>
    </SourceFileSet>
  </BuildConfiguration>
</fmiBuildDescription>
