// Console sample for the C# binding: feeds a speech WAV to a live stream at real-time pace
// (10 ms chunks, as a microphone would deliver them), polls 30 poses a second and prints, for
// each pose, its time, a few bone rotations and the vowel weights.
//   mono motus-sample.exe MODEL.safetensors SPEECH.wav [SECONDS]
using System;
using System.Diagnostics;
using System.IO;
using System.Threading;
using Motus;

static class Program
{
    // 16-bit PCM WAV, first channel, as floats (a host reads its audio its own way).
    static float[] ReadWav(string path, out int rate)
    {
        using (var r = new BinaryReader(File.OpenRead(path)))
        {
            if (new string(r.ReadChars(4)) != "RIFF") throw new InvalidDataException(path + ": not a RIFF file");
            r.ReadInt32();
            if (new string(r.ReadChars(4)) != "WAVE") throw new InvalidDataException(path + ": not a WAVE file");
            int channels = 0, bits = 0;
            rate = 0;
            while (r.BaseStream.Position < r.BaseStream.Length)
            {
                string id = new string(r.ReadChars(4));
                int size = r.ReadInt32();
                if (id == "fmt ")
                {
                    r.ReadInt16();
                    channels = r.ReadInt16();
                    rate = r.ReadInt32();
                    r.ReadBytes(6);
                    bits = r.ReadInt16();
                    r.ReadBytes(size - 16);
                }
                else if (id == "data")
                {
                    if (bits != 16 || channels < 1) throw new InvalidDataException(path + ": not 16-bit PCM");
                    int frames = size / (2 * channels);
                    var x = new float[frames];
                    for (int i = 0; i < frames; ++i)
                    {
                        x[i] = r.ReadInt16() / 32768f;
                        for (int c = 1; c < channels; ++c) r.ReadInt16();
                    }
                    return x;
                }
                else r.ReadBytes(size + (size & 1));
            }
            throw new InvalidDataException(path + ": no data chunk");
        }
    }

    static int Main(string[] args)
    {
        if (args.Length < 2)
        {
            Console.Error.WriteLine("usage: motus-sample MODEL.safetensors SPEECH.wav [SECONDS]");
            return 2;
        }
        double seconds = args.Length > 2 ? double.Parse(args[2], System.Globalization.CultureInfo.InvariantCulture) : 1e9;
        try
        {
            Log.SetHandler((level, line) => Console.WriteLine("log[" + level + "] " + line), LogLevel.Warn);
            float[] speech = ReadWav(args[1], out int rate);
            int total = (int)Math.Min(speech.Length, seconds * rate);
            using (var model = Model.Load(args[0]))
            using (var stream = new SpeechStream(model))
            {
                var info = model.Info;
                Console.WriteLine($"model: {info.Emotions} emotions, {info.Identities} identities, {info.Fps} fps, live steps {info.LiveSteps}");
                int head = -1, leftArm = -1;
                for (int b = 0; b < Skeleton.BoneCount; ++b)
                {
                    string n = Skeleton.BoneName(b);
                    if (n == "Head") head = b;
                    if (n == "LeftUpperArm") leftArm = b;
                }
                var pose = new Pose();
                int chunk = rate / 100, fed = 0, polled = 0;
                var clock = Stopwatch.StartNew();
                double nextPoll = 0;
                // Real-time pace: a chunk when its time has come, a poll every 1/30 s, until
                // the speech is fed and a second past it has been polled.
                while (fed < total || clock.Elapsed.TotalSeconds < (double)total / rate + 1.0)
                {
                    double t = clock.Elapsed.TotalSeconds;
                    while (fed < total && fed <= t * rate)
                    {
                        int n = Math.Min(chunk, total - fed);
                        var part = new float[n];
                        Array.Copy(speech, fed, part, 0, n);
                        if (!stream.Feed(part, rate)) Console.WriteLine("audio dropped (fed too fast)");
                        fed += n;
                    }
                    if (t >= nextPoll)
                    {
                        nextPoll += 1.0 / 30;
                        while (stream.TryPoll(t, pose))
                        {
                            ++polled;
                            Console.WriteLine(string.Format(System.Globalization.CultureInfo.InvariantCulture,
                                "pose t={0:F3} hips=({1:F3},{2:F3},{3:F3}) {4}=({5:F3},{6:F3},{7:F3},{8:F3}) {9}=({10:F3},{11:F3},{12:F3},{13:F3}) A={14:F2} I={15:F2} U={16:F2} E={17:F2} O={18:F2}",
                                pose.Time, pose.RootPosition[0], pose.RootPosition[1], pose.RootPosition[2],
                                Skeleton.BoneName(head), pose.Rotations[4 * head], pose.Rotations[4 * head + 1], pose.Rotations[4 * head + 2], pose.Rotations[4 * head + 3],
                                Skeleton.BoneName(leftArm), pose.Rotations[4 * leftArm], pose.Rotations[4 * leftArm + 1], pose.Rotations[4 * leftArm + 2], pose.Rotations[4 * leftArm + 3],
                                pose.Expressions[0], pose.Expressions[1], pose.Expressions[2], pose.Expressions[3], pose.Expressions[4]));
                        }
                    }
                    Thread.Sleep(2);
                }
                stream.Finish();
                var s = stream.Stats;
                Console.WriteLine(string.Format(System.Globalization.CultureInfo.InvariantCulture,
                    "done: {0} poses polled over {1:F2} s of speech; latency p95 {2:F0} ms; {3} deadline misses",
                    polled, (double)total / rate, s.LatencyMs, s.DeadlineMisses));
            }
            return 0;
        }
        catch (MotusException e)
        {
            Console.Error.WriteLine("motus: " + e.Message + " (" + e.Status + ")");
            return 1;
        }
        catch (Exception e) when (e is IOException || e is InvalidDataException || e is UnauthorizedAccessException)
        {
            Console.Error.WriteLine("motus-sample: " + e.Message);
            return 1;
        }
    }
}
