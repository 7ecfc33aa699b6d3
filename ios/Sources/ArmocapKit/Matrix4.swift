/// A 4x4 transform as 16 `Float` in column-major order: `simd_float4x4`'s memory
/// order, so the translation is in elements 12, 13 and 14. Metres; ARKit's world is
/// right-handed, +Y up, with its origin where the AR session started.
///
/// The portable library has no `simd` on Linux; the app layer converts with
/// `Matrix4(simd)` / `.simd` (see `ArmocapRecorder/SimdBridge.swift`).
public struct Matrix4: Equatable, Sendable {
    public var values: [Float]

    /// `values`: 16 numbers, column-major.
    public init(_ values: [Float]) {
        precondition(values.count == 16, "a 4x4 matrix has 16 values")
        self.values = values
    }

    public static let identity = Matrix4([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])
    /// All zero: the protocol's and the take format's "unknown".
    public static let zero = Matrix4([Float](repeating: 0, count: 16))

    /// A translation by (x, y, z) metres.
    public static func translation(_ x: Float, _ y: Float, _ z: Float) -> Matrix4 {
        var m = identity
        m.values[12] = x
        m.values[13] = y
        m.values[14] = z
        return m
    }

    /// Element at `row`, `column` (0-based).
    public subscript(row: Int, column: Int) -> Float {
        get { values[column * 4 + row] }
        set { values[column * 4 + row] = newValue }
    }

    /// The translation (elements 12, 13, 14).
    public var translation: (x: Float, y: Float, z: Float) { (values[12], values[13], values[14]) }

    /// `self * other` (apply `other` first), as `simd_mul` does.
    public static func * (a: Matrix4, b: Matrix4) -> Matrix4 {
        var out = [Float](repeating: 0, count: 16)
        for c in 0..<4 {
            for r in 0..<4 {
                var s: Float = 0
                for k in 0..<4 { s += a.values[k * 4 + r] * b.values[c * 4 + k] }
                out[c * 4 + r] = s
            }
        }
        return Matrix4(out)
    }

    public var isFinite: Bool { values.allSatisfy { $0.isFinite } }
}
