import Foundation

/// What the takes list shows of a recorded `.take.jsonl`: frames, duration, size and
/// date, read from the file as it stands (a take cut off by a crash included).
public struct TakeFileSummary: Equatable, Sendable {
    public var frames: Int
    /// Seconds from the first frame to the last (0 with fewer than two frames).
    public var duration: Double
    public var bytes: Int
    public var modified: Date

    /// Reads `path`: counts the frame lines and takes `t` from the last whole one.
    public init(path: String) throws {
        let url = URL(fileURLWithPath: path)
        let attributes = try FileManager.default.attributesOfItem(atPath: path)
        bytes = (attributes[.size] as? NSNumber)?.intValue ?? 0
        modified = attributes[.modificationDate] as? Date ?? Date(timeIntervalSince1970: 0)
        let data = try Data(contentsOf: url, options: .mappedIfSafe)
        var newlines = 0
        var lastWhole: Range<Int>? = nil
        var start = 0
        data.withUnsafeBytes { (buf: UnsafeRawBufferPointer) in
            for (i, byte) in buf.enumerated() where byte == 0x0A {
                newlines += 1
                if newlines > 1 { lastWhole = start..<i }
                start = i + 1
            }
        }
        frames = max(0, newlines - 1)  // a line cut off at the end is not a frame
        duration = 0
        if let r = lastWhole,
           let o = (try? JSONSerialization.jsonObject(with: data.subdata(in: r))) as? [String: Any],
           let t = o["t"] as? Double {
            duration = t
        }
    }
}
