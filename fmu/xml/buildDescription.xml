<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="ArticulatedTractorTrailer" description="compile these C99 sources into a shared library with the FMI 3 headers">
    <SourceFileSet language="C99">
      <SourceFile name="model.c"/>
      <SourceFile name="instance.c"/>
      <SourceFile name="snapshot.c"/>
      <SourceFile name="real_text.c"/>
      <SourceFile name="fmi3.c"/>
    </SourceFileSet>
    <Library name="m" description="the C maths library (sin, cos, sincos...): link with -lm on POSIX systems"/>
  </BuildConfiguration>
</fmiBuildDescription>
