// The ARKit layer: body tracking at 60 Hz, each ARFrame that carries the body anchor
// turned into a TakeFrame at once (ARFrames are never kept: ARKit stops delivering
// frames when the app holds on to them).
#if canImport(ARKit)
import ARKit
import ArmocapKit
import UIKit

/// Runs the AR session and hands every body frame to `onFrame` on `queue`.
final class BodyCapture: NSObject, ARSessionDelegate {
    let session: ARSession
    /// All capture work (writing, streaming) happens on this serial queue.
    let queue = DispatchQueue(label: "org.armocap.capture", qos: .userInteractive)
    var onFrame: ((TakeFrame) -> Void)?
    var onError: ((String) -> Void)?
    /// The joints' screen points for the overlay (set on `queue`, read on main).
    var onOverlay: (([CGPoint?], [Bool]) -> Void)?
    var viewportSize = CGSize(width: 390, height: 844)
    var orientation: UIInterfaceOrientation = .portrait

    static var isSupported: Bool { ARBodyTrackingConfiguration.isSupported }

    init(session: ARSession) {
        self.session = session
        super.init()
        session.delegate = self
        session.delegateQueue = queue
    }

    /// The take header: ARKit's skeleton definition, its neutral skeleton, the device.
    static func header() -> TakeHeader? {
        let definition = ARSkeletonDefinition.defaultBody3D
        guard let neutral = definition.neutralBodySkeleton3D else { return nil }
        var source: [String: String] = [
            "app": "armocap recorder",
            "app_version": Bundle.main.object(forInfoDictionaryKey: "CFBundleShortVersionString") as? String ?? "?",
            "device": deviceModel(),
            "os": "\(UIDevice.current.systemName) \(UIDevice.current.systemVersion)",
            "arkit": "ARBodyTrackingConfiguration, automaticSkeletonScaleEstimationEnabled",
        ]
        if let format = videoFormat() {
            source["video_format"] = "\(Int(format.imageResolution.width))x\(Int(format.imageResolution.height))@\(format.framesPerSecond)"
        }
        return TakeHeader(joints: definition.jointNames, parents: definition.parentIndices,
                          neutralLocal: neutral.jointLocalTransforms.map(Matrix4.init),
                          fps: Double(videoFormat()?.framesPerSecond ?? 60), source: source,
                          neutralModel: neutral.jointModelTransforms.map(Matrix4.init))
    }

    /// The 60 Hz format with the most pixels, if the device has one.
    static func videoFormat() -> ARConfiguration.VideoFormat? {
        ARBodyTrackingConfiguration.supportedVideoFormats
            .filter { $0.framesPerSecond == 60 }
            .max { $0.imageResolution.width * $0.imageResolution.height < $1.imageResolution.width * $1.imageResolution.height }
    }

    func start() {
        let configuration = ARBodyTrackingConfiguration()
        configuration.automaticSkeletonScaleEstimationEnabled = true
        if let format = BodyCapture.videoFormat() { configuration.videoFormat = format }
        session.run(configuration, options: [.resetTracking, .removeExistingAnchors])
    }

    func pause() { session.pause() }

    // -- ARSessionDelegate (on `queue`) ------------------------------------------------

    func session(_ session: ARSession, didUpdate frame: ARFrame) {
        // the anchor and the timestamp of the same ARFrame: never session.currentFrame
        guard let body = frame.anchors.lazy.compactMap({ $0 as? ARBodyAnchor }).first else { return }
        let skeleton = body.skeleton
        let n = skeleton.definition.jointCount
        let camera = frame.camera
        var state: TrackingState = .normal
        var reason = ""
        switch camera.trackingState {
        case .normal: state = .normal
        case .notAvailable: state = .notAvailable
        case .limited(let why):
            state = .limited
            switch why {
            case .initializing: reason = "initializing"
            case .excessiveMotion: reason = "excessiveMotion"
            case .insufficientFeatures: reason = "insufficientFeatures"
            case .relocalizing: reason = "relocalizing"
            @unknown default: reason = "unknown"
            }
        }
        let model = skeleton.jointModelTransforms
        let take = TakeFrame(timestamp: frame.timestamp, anchor: Matrix4(body.transform), model: model.map(Matrix4.init),
                             tracked: body.isTracked, jointTracked: (0..<n).map { skeleton.isJointTracked($0) },
                             scale: Float(body.estimatedScaleFactor), camera: Matrix4(camera.transform),
                             intrinsics: columnMajor(camera.intrinsics), state: state, reason: reason)
        onFrame?(take)
        if let overlay = onOverlay {
            let points: [CGPoint?] = model.map { m in
                let world = body.transform * m
                let p = simd_float3(world.columns.3.x, world.columns.3.y, world.columns.3.z)
                return camera.projectPoint(p, orientation: orientation, viewportSize: viewportSize)
            }
            overlay(points, take.jointTracked)
        }
    }

    func session(_ session: ARSession, didFailWithError error: Error) {
        onError?(error.localizedDescription)
    }
}

/// `iPhone15,2`-style model identifier (UIDevice only says "iPhone").
func deviceModel() -> String {
    var info = utsname()
    uname(&info)
    return withUnsafeBytes(of: &info.machine) { raw in
        String(decoding: raw.prefix { $0 != 0 }, as: UTF8.self)
    }
}
#endif
