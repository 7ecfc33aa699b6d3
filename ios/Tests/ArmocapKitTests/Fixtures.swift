import ArmocapKit
import Foundation

/// A small take: a chain of `joints` joints, frames at 60 fps from timestamp `t0`.
func makeHeader(joints n: Int = 5) -> TakeHeader {
    TakeHeader(joints: (0..<n).map { $0 == 0 ? "root" : "joint_\($0)" }, parents: (0..<n).map { $0 - 1 },
               neutralLocal: (0..<n).map { Matrix4.translation(0, $0 == 0 ? 0 : 0.1, 0) }, fps: 60,
               source: ["app": "tests", "model": "iPhone \"test\""])
}

func makeFrame(_ k: Int, joints n: Int = 5, t0: Double = 1000) -> TakeFrame {
    let x = Float(k) * 0.01
    return TakeFrame(timestamp: t0 + Double(k) / 60, anchor: .translation(x, 0.9, -2),
                     model: (0..<n).map { Matrix4.translation(0.1 * Float($0), 0.3 + x, 1.0 / 3.0) },
                     tracked: k % 7 != 3, jointTracked: (0..<n).map { ($0 + k) % 4 != 0 },
                     scale: 0.97, camera: .translation(0, 1.4, 1.5), intrinsics: [1500, 0, 0, 0, 1500, 0, 960, 540, 1],
                     state: k % 5 == 0 ? .limited : .normal, reason: k % 5 == 0 ? "excessiveMotion" : "")
}

func temporaryPath(_ name: String) -> String {
    let dir = FileManager.default.temporaryDirectory.appendingPathComponent("armocapkit-\(UUID().uuidString)")
    try? FileManager.default.createDirectory(at: dir, withIntermediateDirectories: true)
    return dir.appendingPathComponent(name).path
}

func lines(of path: String) -> [String] {
    let text = (try? String(contentsOfFile: path, encoding: .utf8)) ?? ""
    return text.split(separator: "\n", omittingEmptySubsequences: false).map(String.init)
}

func object(_ line: String) -> [String: Any] {
    (try? JSONSerialization.jsonObject(with: Data(line.utf8))) as? [String: Any] ?? [:]
}

/// A clock the test moves by hand.
final class ManualClock: @unchecked Sendable {
    var now = 0.0
    func read() -> Double { now }
}
