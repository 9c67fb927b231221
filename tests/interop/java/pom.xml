<?xml version="1.0" encoding="UTF-8"?>
<!-- The FMI4j importer (Maven Central: info.laht.fmi4j:fmi-import) for the FMI 2.0 interop test.
     Not a build: .ci/run resolves it once with
       mvn -q -B -f tests/interop/java/pom.xml dependency:build-classpath -Dmdep.outputFile=<file>
     and the test compiles Fmi4jDriver.java against that class path (javac, offline). -->
<project xmlns="http://maven.apache.org/POM/4.0.0"
         xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
         xsi:schemaLocation="http://maven.apache.org/POM/4.0.0 http://maven.apache.org/xsd/maven-4.0.0.xsd">
  <modelVersion>4.0.0</modelVersion>
  <groupId>arnn-cosim.tests</groupId>
  <artifactId>fmi4j-driver</artifactId>
  <version>1</version>
  <packaging>pom</packaging>
  <dependencies>
    <dependency>
      <groupId>info.laht.fmi4j</groupId>
      <artifactId>fmi-import</artifactId>
      <version>0.38.0</version>
    </dependency>
  </dependencies>
</project>
