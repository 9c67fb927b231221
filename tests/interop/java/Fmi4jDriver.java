import java.io.File;

import no.ntnu.ihb.fmi4j.FmiStatus;
import no.ntnu.ihb.fmi4j.importer.fmi2.CoSimulationSlave;
import no.ntnu.ihb.fmi4j.importer.fmi2.Fmu;

/**
 * One FMI 2.0 Co-Simulation FMU run alone by FMI4j (its inputs held at their start values), with
 * an FMU-state round trip.
 *
 * <pre>java Fmi4jDriver FMU H N_STEPS VR[,VR...]</pre>
 *
 * Steps t_k = k H (k = 0 .. N_STEPS - 1) after setupExperiment(0, N_STEPS H), reading the Real
 * value references after each step.  At step N_STEPS / 2 it takes the FMU state, serializes it
 * and goes on to the end; then it sets the state taken and replays the second half, and sets a
 * state deserialized from the bytes and replays it again.  Every sample is one line on stdout,
 * "RUN k v1 v2 ...", "STATE k ..." and "BLOB k ...", the values in Java's exact hexadecimal form
 * (Double.toHexString), so the test compares them bit for bit.  Exit status 1 and a message on
 * stderr when a call fails.
 */
public final class Fmi4jDriver {

    private static void sample(String tag, int k, CoSimulationSlave slave, long[] vrs, double[] values) {
        FmiStatus status = slave.readReal(vrs, values);
        if (status != FmiStatus.OK) {
            fail("fmi2GetReal returned " + status + " after step " + k);
        }
        StringBuilder line = new StringBuilder(tag).append(' ').append(k);
        for (double v : values) {
            line.append(' ').append(Double.toHexString(v));
        }
        System.out.println(line);
    }

    private static void steps(String tag, CoSimulationSlave slave, int from, int to, double h, long[] vrs,
                              double[] values) {
        for (int k = from; k < to; k++) {
            if (!slave.doStep(k * h, h)) {
                fail("fmi2DoStep at t = " + (k * h) + " returned " + slave.getLastStatus());
            }
            sample(tag, k + 1, slave, vrs, values);
        }
    }

    private static void fail(String message) {
        System.err.println("Fmi4jDriver: " + message);
        System.exit(1);
    }

    public static void main(String[] args) throws Exception {
        if (args.length != 4) {
            fail("usage: Fmi4jDriver FMU H N_STEPS VR[,VR...]");
        }
        double h = Double.parseDouble(args[1]);
        int n = Integer.parseInt(args[2]);
        String[] parts = args[3].split(",");
        long[] vrs = new long[parts.length];
        for (int i = 0; i < parts.length; i++) {
            vrs[i] = Long.parseLong(parts[i]);
        }
        double[] values = new double[vrs.length];
        int half = n / 2;
        try (Fmu fmu = Fmu.from(new File(args[0]))) {
            CoSimulationSlave slave = fmu.asCoSimulationFmu().newInstance("fmu");
            if (!slave.setupExperiment(0.0, n * h, 0.0) || !slave.enterInitializationMode()
                    || !slave.exitInitializationMode()) {
                fail("initialization returned " + slave.getLastStatus());
            }
            sample("RUN", 0, slave, vrs, values);
            steps("RUN", slave, 0, half, h, vrs, values);
            long state = slave.getFMUstate();
            byte[] blob = slave.serializeFMUstate(state);
            steps("RUN", slave, half, n, h, vrs, values);
            if (!slave.setFMUstate(state)) {
                fail("fmi2SetFMUstate returned " + slave.getLastStatus());
            }
            steps("STATE", slave, half, n, h, vrs, values);
            long restored = slave.deSerializeFMUstate(blob);
            if (!slave.setFMUstate(restored)) {
                fail("fmi2SetFMUstate (deserialized) returned " + slave.getLastStatus());
            }
            steps("BLOB", slave, half, n, h, vrs, values);
            if (!slave.freeFMUstate(state) || !slave.freeFMUstate(restored)) {
                fail("fmi2FreeFMUstate returned " + slave.getLastStatus());
            }
            slave.terminate();
            slave.close();
        }
    }
}
