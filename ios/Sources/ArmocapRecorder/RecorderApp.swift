// The app: a camera view with the skeleton over the body, the record button and the
// capture's vital signs; the takes list; the live link to armocap serve.
#if canImport(SwiftUI) && canImport(ARKit)
import ArmocapKit
import SwiftUI

@main
struct RecorderApp: App {
    @StateObject private var model = RecorderModel()
    @Environment(\.scenePhase) private var phase

    var body: some Scene {
        WindowGroup {
            CaptureScreen().environmentObject(model)
        }
        .onChange(of: phase) { _, newPhase in
            switch newPhase {
            case .active: model.start()
            case .background: model.pause()  // stops and syncs the recording
            default: break
            }
        }
    }
}
#endif
