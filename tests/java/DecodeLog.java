// Reads an LCM log the way lcm-spy and lcm-logplayer-gui decode it: every LCM type on the class path found by
// lcm-spy's own LCMTypeDatabase (by fingerprint, the first 8 bytes of each message), each event decoded by its
// class's byte[] constructor. Prints one line per channel: CHANNEL TYPE DECODED UNKNOWN FAILED.
//   java -cp lcm.jar:dualarm_lcm_types.jar:CLASSES DecodeLog LOG
import java.io.DataInputStream;
import java.io.ByteArrayInputStream;
import java.io.EOFException;
import java.io.IOException;
import java.util.TreeMap;

import lcm.logging.Log;
import lcm.spy.LCMTypeDatabase;

public class DecodeLog {
    public static void main(String[] args) throws Exception {
        LCMTypeDatabase db = new LCMTypeDatabase();
        Log log = new Log(args[0], "r");
        TreeMap<String, long[]> counts = new TreeMap<>();
        TreeMap<String, String> types = new TreeMap<>();
        while (true) {
            Log.Event ev;
            try {
                ev = log.readNext();
            } catch (EOFException e) {
                break;
            }
            long[] c = counts.computeIfAbsent(ev.channel, k -> new long[3]);
            if (ev.data.length < 8) {
                c[2]++;
                continue;
            }
            long fp = new DataInputStream(new ByteArrayInputStream(ev.data)).readLong();
            Class<?> cls = db.getClassByFingerprint(fp);
            if (cls == null) {
                c[1]++;
                continue;
            }
            try {
                cls.getConstructor(byte[].class).newInstance((Object) ev.data);
                c[0]++;
                types.put(ev.channel, cls.getName());
            } catch (ReflectiveOperationException e) {
                c[2]++;
            }
        }
        log.close();
        for (String ch : counts.keySet()) {
            long[] c = counts.get(ch);
            System.out.println(ch + " " + types.getOrDefault(ch, "-") + " " + c[0] + " " + c[1] + " " + c[2]);
        }
    }
}
