// C# binding for motus (include/motus.h): P/Invoke into libmotus.so (Linux, Mono/.NET) or
// motus.dll (Windows, Unity). Handles are SafeHandles (freed when disposed or collected); a
// failed call throws MotusException carrying the status and motus_last_error's text. No unsafe
// code, so a Unity project needs no "Allow unsafe code". Strings go in and out as UTF-8.
// docs/unity.md shows it driving a Humanoid avatar.
using System;
using System.Runtime.InteropServices;
using System.Text;

namespace Motus
{
    public enum Status
    {
        Ok = 0, NotReady = 1, InvalidArgument = -1, BadInput = -2, Runtime = -3, OutOfMemory = -4,
        Unavailable = -5, Internal = -6, AudioDropped = -7
    }

    public enum Mode { Live = 0, Offline = 1 }

    /// <summary>Unity: left-handed, Y up, facing +Z (what a Humanoid wants). Canonical: right-handed.</summary>
    public enum Space { Unity = 0, Canonical = 1 }

    public enum LogLevel { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 }

    public class MotusException : Exception
    {
        public Status Status { get; }
        public MotusException(Status status, string message) : base(message) { Status = status; }
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct Params
    {
        internal UIntPtr size;
        public int Threads;        // model worker threads; 0 = all cores offline, one live
        public int SamplerSteps;   // 0 = the model's default for the mode
        public float Guidance;     // < 0 = the model's default for the mode
        public int Emotion;        // Model.EmotionIndex("happy")
        public int Identity;       // Model.IdentityIndex("beat2_scott")
        public ulong Seed;
        public Space Space;
        public Mode Mode;
        // Since 0.5 (docs/retrieval.md): 0 = the model's default for each.
        public Retrieval Retrieval;
        public float RetrievalStrength;  // 0..1
        internal IntPtr library;         // NULL = $MOTUS_LIBRARY, else the shipped library
    }

    public enum Retrieval { Default = 0, Off = 1, Inpaint = 2, Guide = 3, Init = 4 }

    [StructLayout(LayoutKind.Sequential)]
    public struct ModelInfo
    {
        internal UIntPtr size;
        public int OfflineSteps, LiveSteps;
        public float OfflineGuidance, LiveGuidance;
        public float SmoothHz;
        public int Emotions, Identities;
        public int Fps;
        public float LiveSmoothHz;
    }

    [StructLayout(LayoutKind.Sequential)]
    public struct Stats
    {
        internal UIntPtr size;
        public double LatencyMs, MedianLatencyMs;
        public ulong DeadlineMisses, PosesOut, AudioDropped, AudioNonfinite, AudioClipped, PosesDropped;
        public int SamplerSteps;
        public float Guidance;
        public double WindowMs, WindowBudgetMs;
    }

    /// <summary>One pose: Hips position (metres), a local rotation per bone (x, y, z, w; bone i at
    /// Rotations[4i..4i+3], named by Skeleton.BoneName(i)) and the expression weights.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public class Pose
    {
        public double Time;
        [MarshalAs(UnmanagedType.ByValArray, SizeConst = 3)] public float[] RootPosition = new float[3];
        [MarshalAs(UnmanagedType.ByValArray, SizeConst = Skeleton.BoneCount * 4)]
        public float[] Rotations = new float[Skeleton.BoneCount * 4];
        [MarshalAs(UnmanagedType.ByValArray, SizeConst = Skeleton.ExpressionCount)]
        public float[] Expressions = new float[Skeleton.ExpressionCount];
    }

    internal static class Native
    {
        const string Lib = "motus";  // motus.dll on Windows, libmotus.so on Linux

        [UnmanagedFunctionPointer(CallingConvention.Cdecl)]
        internal delegate void LogFn(int level, IntPtr message, IntPtr user);

        [DllImport(Lib)] internal static extern Params motus_default_params();
        [DllImport(Lib)] internal static extern IntPtr motus_status_str(int status);
        [DllImport(Lib)] internal static extern int motus_log_set(LogFn fn, IntPtr user, int minLevel);
        [DllImport(Lib)] internal static extern int motus_model_load(byte[] path, out ModelHandle model);
        [DllImport(Lib)] internal static extern void motus_model_free(IntPtr model);
        [DllImport(Lib)] internal static extern int motus_model_info_get(ModelHandle model, ref ModelInfo info);
        [DllImport(Lib)] internal static extern int motus_model_emotion_index(ModelHandle model, byte[] name);
        [DllImport(Lib)] internal static extern int motus_model_identity_index(ModelHandle model, byte[] name);
        [DllImport(Lib)] internal static extern int motus_stream_create(ModelHandle model, ref Params p, out StreamHandle s);
        [DllImport(Lib)] internal static extern void motus_stream_free(IntPtr stream);
        [DllImport(Lib)] internal static extern int motus_stream_feed_audio(StreamHandle s, float[] samples, UIntPtr count, int rate);
        [DllImport(Lib)] internal static extern int motus_stream_finish(StreamHandle s);
        [DllImport(Lib)] internal static extern int motus_stream_poll_pose(StreamHandle s, double now, [Out] Pose pose);
        [DllImport(Lib)] internal static extern int motus_stream_set_style(StreamHandle s, int emotion, int identity);
        [DllImport(Lib)] internal static extern int motus_stream_set_guidance(StreamHandle s, float g);
        [DllImport(Lib)] internal static extern int motus_stream_get_guidance(StreamHandle s, out float g);
        [DllImport(Lib)] internal static extern int motus_stream_set_smoothing(StreamHandle s, float hz);
        [DllImport(Lib)] internal static extern int motus_stream_get_smoothing(StreamHandle s, out float hz);
        [DllImport(Lib)] internal static extern int motus_stream_get_stats(StreamHandle s, ref Stats stats);
        [DllImport(Lib)] internal static extern IntPtr motus_stream_last_error(StreamHandle s);
        [DllImport(Lib)] internal static extern IntPtr motus_last_error(IntPtr ctx);
        [DllImport(Lib)] internal static extern IntPtr motus_bone_name(int bone);
        [DllImport(Lib)] internal static extern int motus_bone_parent(int bone);
        [DllImport(Lib)] internal static extern IntPtr motus_expression_name(int i);
        [DllImport(Lib)] internal static extern IntPtr motus_expression_name_vrm1(int i);

        internal static byte[] Utf8(string s) => Encoding.UTF8.GetBytes((s ?? "") + "\0");

        internal static string Str(IntPtr p)
        {
            if (p == IntPtr.Zero) return null;
            int n = 0;
            while (Marshal.ReadByte(p, n) != 0) ++n;
            var bytes = new byte[n];
            Marshal.Copy(p, bytes, 0, n);
            return Encoding.UTF8.GetString(bytes);
        }

        // Throws for an error status; returns the status otherwise (Ok, NotReady, AudioDropped).
        internal static Status Check(int status, Func<string> error)
        {
            if (status >= 0 || status == (int)Status.AudioDropped) return (Status)status;
            string msg = error();
            if (string.IsNullOrEmpty(msg)) msg = Str(motus_status_str(status));
            throw new MotusException((Status)status, msg);
        }
    }

    public sealed class ModelHandle : SafeHandle
    {
        ModelHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid => handle == IntPtr.Zero;
        protected override bool ReleaseHandle() { Native.motus_model_free(handle); return true; }
    }

    public sealed class StreamHandle : SafeHandle
    {
        StreamHandle() : base(IntPtr.Zero, true) { }
        public override bool IsInvalid => handle == IntPtr.Zero;
        protected override bool ReleaseHandle() { Native.motus_stream_free(handle); return true; }
    }

    /// <summary>A loaded .safetensors model: shared and read-only, any number of streams on it.</summary>
    public sealed class Model : IDisposable
    {
        internal readonly ModelHandle Handle;
        Model(ModelHandle h) { Handle = h; }

        public static Model Load(string path)
        {
            int st = Native.motus_model_load(Native.Utf8(path), out ModelHandle h);
            Native.Check(st, () => Native.Str(Native.motus_last_error(IntPtr.Zero)));
            return new Model(h);
        }

        public ModelInfo Info
        {
            get
            {
                var info = new ModelInfo { size = (UIntPtr)Marshal.SizeOf(typeof(ModelInfo)) };
                Native.Check(Native.motus_model_info_get(Handle, ref info), () => "");
                return info;
            }
        }

        public int EmotionIndex(string name) => Index(Native.motus_model_emotion_index(Handle, Native.Utf8(name)), "emotion", name);
        public int IdentityIndex(string name) => Index(Native.motus_model_identity_index(Handle, Native.Utf8(name)), "identity", name);

        static int Index(int r, string what, string name)
        {
            if (r >= 0) return r;
            throw new MotusException((Status)r, $"no {what} '{name}' in the model's table");
        }

        public void Dispose() => Handle.Dispose();
    }

    /// <summary>One speech stream: feed audio, poll poses (30 per second of speech).</summary>
    public sealed class SpeechStream : IDisposable
    {
        readonly StreamHandle h;
        readonly Model model;  // kept referenced (the native stream keeps its own reference too)

        public static Params DefaultParams()
        {
            var p = Native.motus_default_params();
            p.size = (UIntPtr)Marshal.SizeOf(typeof(Params));
            return p;
        }

        public SpeechStream(Model model) : this(model, DefaultParams()) { }

        public SpeechStream(Model model, Params p)
        {
            this.model = model;
            p.size = (UIntPtr)Marshal.SizeOf(typeof(Params));
            int st = Native.motus_stream_create(model.Handle, ref p, out h);
            Native.Check(st, () => Native.Str(Native.motus_last_error(IntPtr.Zero)));
        }

        string Error() => Native.Str(Native.motus_stream_last_error(h));

        /// <summary>Queues mono samples (count from offset). Returns false when the live input
        /// queue was full and some were dropped (fed faster than real time); the stream goes on.</summary>
        public bool Feed(float[] samples, int count, int sampleRate)
        {
            if (samples == null || count < 0 || count > samples.Length) throw new ArgumentOutOfRangeException(nameof(count));
            return Native.Check(Native.motus_stream_feed_audio(h, samples, (UIntPtr)count, sampleRate), Error) == Status.Ok;
        }

        public bool Feed(float[] samples, int sampleRate) => Feed(samples, samples.Length, sampleRate);

        /// <summary>The end of the speech: what remains is turned into poses.</summary>
        public void Finish() => Native.Check(Native.motus_stream_finish(h), Error);

        /// <summary>Fills `pose` with the next pose due at or before `now` seconds of stream time
        /// (now &lt; 0: the next one as soon as it exists); false when none is due yet.</summary>
        public bool TryPoll(double now, Pose pose) => Native.Check(Native.motus_stream_poll_pose(h, now, pose), Error) == Status.Ok;

        public void SetStyle(int emotion, int identity) => Native.Check(Native.motus_stream_set_style(h, emotion, identity), Error);

        public float Guidance
        {
            get { Native.Check(Native.motus_stream_get_guidance(h, out float g), Error); return g; }
            set => Native.Check(Native.motus_stream_set_guidance(h, value), Error);
        }

        /// <summary>Output low-pass cutoff in Hz, 0 = off (below 15).</summary>
        public float Smoothing
        {
            get { Native.Check(Native.motus_stream_get_smoothing(h, out float hz), Error); return hz; }
            set => Native.Check(Native.motus_stream_set_smoothing(h, value), Error);
        }

        public Stats Stats
        {
            get
            {
                var s = new Stats { size = (UIntPtr)Marshal.SizeOf(typeof(Stats)) };
                Native.Check(Native.motus_stream_get_stats(h, ref s), Error);
                return s;
            }
        }

        public void Dispose()
        {
            h.Dispose();
            GC.KeepAlive(model);
        }
    }

    public static class Skeleton
    {
        public const int BoneCount = 52;
        public const int ExpressionCount = 10;
        /// <summary>Unity HumanBodyBones name ("Hips", "LeftUpperArm", ...).</summary>
        public static string BoneName(int bone) => Native.Str(Native.motus_bone_name(bone));
        public static int BoneParent(int bone) => Native.motus_bone_parent(bone);
        /// <summary>VRM 0.x preset ("A", "I", "U", "E", "O", "Blink", "Joy", ...).</summary>
        public static string ExpressionName(int i) => Native.Str(Native.motus_expression_name(i));
        /// <summary>VRM 1.0 name ("aa", "ih", "ou", "ee", "oh", "blink", "happy", ...).</summary>
        public static string ExpressionNameVrm1(int i) => Native.Str(Native.motus_expression_name_vrm1(i));
    }

    /// <summary>The library's log lines, from any of its threads (keep the handler quick, and
    /// in Unity hand the text to the main thread before touching the scene).</summary>
    public static class Log
    {
        static Action<LogLevel, string> handler;
        static readonly Native.LogFn trampoline = OnLog;  // kept alive: native code holds it

        [AOT.MonoPInvokeCallback(typeof(Native.LogFn))]
        static void OnLog(int level, IntPtr message, IntPtr user)
        {
            var h = handler;
            if (h != null) h((LogLevel)level, Native.Str(message));
        }

        /// <summary>Lines at minLevel and above go to `h`; null restores stderr.</summary>
        public static void SetHandler(Action<LogLevel, string> h, LogLevel minLevel = LogLevel.Info)
        {
            handler = h;
            Native.Check(Native.motus_log_set(h == null ? null : trampoline, IntPtr.Zero, (int)minLevel), () => "");
        }
    }
}

#if !UNITY_5_3_OR_NEWER  // Unity has its own
namespace AOT
{
    /// <summary>Marks a static method that native code calls back (IL2CPP compiles it ahead of
    /// time under this attribute's name; Mono and .NET ignore it).</summary>
    [AttributeUsage(AttributeTargets.Method)]
    public sealed class MonoPInvokeCallbackAttribute : Attribute
    {
        public MonoPInvokeCallbackAttribute(Type type) { }
    }
}
#endif
