//! The batch-engine files in `deploy/` (docs/EVALUATION.md, "Running on a batch
//! engine"), checked without the engines and without network: the Kubernetes Indexed
//! Job takes its shard from the completion index and writes it where the merge Job
//! reads; the Slurm job array's `--array` range is its shard count, and the script
//! passes `--shard K/N` from `SLURM_ARRAY_TASK_ID`; the container image copies every
//! file a protocol names. (`tests/run_all.sh` builds the image where a Docker daemon is
//! reachable.)

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use serde_yaml::Value;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn read(path: &str) -> String {
    fs::read_to_string(repo().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Every document of a multi-document YAML file.
fn documents(path: &str) -> Vec<Value> {
    serde_yaml::Deserializer::from_str(&read(path))
        .map(|d| Value::deserialize(d).unwrap_or_else(|e| panic!("{path}: {e}")))
        .collect()
}

/// `v[a][b]...`, or a panic naming the missing path.
fn at<'a>(v: &'a Value, keys: &[&str]) -> &'a Value {
    keys.iter().fold(v, |v, k| {
        v.get(*k)
            .unwrap_or_else(|| panic!("no {} in {v:?}", keys.join(".")))
    })
}

fn str_at<'a>(v: &'a Value, keys: &[&str]) -> &'a str {
    at(v, keys)
        .as_str()
        .unwrap_or_else(|| panic!("{} is not a string", keys.join(".")))
}

fn strings(v: &Value) -> Vec<String> {
    v.as_sequence()
        .unwrap_or_else(|| panic!("not a list: {v:?}"))
        .iter()
        .map(|s| s.as_str().map(String::from).expect("a string"))
        .collect()
}

/// The one document of `kind` named `name`.
fn find<'a>(docs: &'a [Value], kind: &str, name: &str) -> &'a Value {
    let found: Vec<&Value> = docs
        .iter()
        .filter(|d| d.get("kind").and_then(Value::as_str) == Some(kind))
        .filter(|d| d["metadata"]["name"].as_str() == Some(name))
        .collect();
    assert_eq!(found.len(), 1, "one {kind} {name}");
    found[0]
}

/// The only container of a Job, and the mount path of the volume backed by the claim.
fn container_and_claim_mount<'a>(job: &'a Value, claim: &str) -> (&'a Value, String) {
    let pod = at(job, &["spec", "template", "spec"]);
    assert_eq!(str_at(pod, &["restartPolicy"]), "Never");
    let containers = at(pod, &["containers"]).as_sequence().unwrap();
    assert_eq!(containers.len(), 1);
    let volume = at(pod, &["volumes"])
        .as_sequence()
        .unwrap()
        .iter()
        .find(|v| v["persistentVolumeClaim"]["claimName"].as_str() == Some(claim))
        .unwrap_or_else(|| panic!("no volume of claim {claim}"));
    let volume = str_at(volume, &["name"]);
    let mount = at(&containers[0], &["volumeMounts"])
        .as_sequence()
        .unwrap()
        .iter()
        .find(|m| m["name"].as_str() == Some(volume))
        .unwrap_or_else(|| panic!("volume {volume} not mounted"));
    (&containers[0], str_at(mount, &["mountPath"]).to_string())
}

#[test]
fn deploy_kubernetes_indexed_job_shards_by_completion_index() {
    let docs = documents("deploy/kubernetes/datagen.yaml");
    let job = find(&docs, "Job", "vantage-datagen");
    assert_eq!(str_at(job, &["apiVersion"]), "batch/v1");
    assert_eq!(str_at(job, &["spec", "completionMode"]), "Indexed");
    let n = at(job, &["spec", "completions"]).as_u64().unwrap();
    assert!(n >= 1);
    assert!(at(job, &["spec", "parallelism"]).as_u64().unwrap() <= n);

    let pvc = find(&docs, "PersistentVolumeClaim", "vantage-shards");
    assert_eq!(
        strings(at(pvc, &["spec", "accessModes"])),
        ["ReadWriteMany"]
    );
    let (container, mount) = container_and_claim_mount(job, "vantage-shards");

    // The environment: which variable holds the completion index, and the values.
    let env = at(container, &["env"]).as_sequence().unwrap();
    let index_var = env
        .iter()
        .find(|e| {
            e["valueFrom"]["fieldRef"]["fieldPath"].as_str()
                == Some("metadata.annotations['batch.kubernetes.io/job-completion-index']")
        })
        .map(|e| str_at(e, &["name"]).to_string())
        .expect("an env var from the completion index annotation");
    let expand = |arg: &str, index: &str| {
        env.iter().fold(arg.to_string(), |a, e| {
            let name = str_at(e, &["name"]);
            let value = if name == index_var {
                Some(index)
            } else {
                e["value"].as_str()
            };
            value.map_or(a.clone(), |v| a.replace(&format!("$({name})"), v))
        })
    };

    let args = strings(at(container, &["args"]));
    assert!(
        ["datagen", "evaluate"].contains(&args[0].as_str()),
        "{args:?}"
    );
    let after = |flag: &str| {
        let i = args
            .iter()
            .position(|a| a == flag)
            .unwrap_or_else(|| panic!("no {flag} in {args:?}"));
        args[i + 1].clone()
    };
    let (shard, out) = (after("--shard"), after("--out"));
    for k in 0..n {
        let k = k.to_string();
        assert_eq!(expand(&shard, &k), format!("{k}/{n}"), "--shard {shard}");
        let dir = expand(&out, &k);
        assert!(
            dir.starts_with(&format!("{mount}/")) && dir.contains(&k),
            "--out {dir} is not the shard's own directory on the volume at {mount}"
        );
    }
    assert_ne!(expand(&out, "0"), expand(&out, "1"));

    // The merge Job reads every shard directory from the same claim.
    let merge_docs = documents("deploy/kubernetes/merge.yaml");
    let merge = find(&merge_docs, "Job", "vantage-merge");
    let (merge_container, merge_mount) = container_and_claim_mount(merge, "vantage-shards");
    assert_eq!(merge_mount, mount);
    assert_eq!(
        str_at(merge_container, &["image"]),
        str_at(container, &["image"])
    );
    let command = [
        strings(at(merge_container, &["command"])),
        strings(at(merge_container, &["args"])),
    ]
    .concat()
    .join(" ");
    let glob = expand(&out, "*");
    assert!(
        command.contains("vantage merge --out ") && command.ends_with(&format!(" {glob}")),
        "the merge {command:?} does not read {glob}"
    );
}

/// The value of `NAME=` at the start of a line of a shell script.
fn shell_assignment(script: &str, name: &str) -> String {
    script
        .lines()
        .find_map(|l| l.strip_prefix(&format!("{name}=")))
        .unwrap_or_else(|| panic!("no {name}= line"))
        .to_string()
}

fn bash(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut cmd = Command::new("bash");
    cmd.args(args).current_dir(repo());
    for var in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_CPUS_PER_TASK",
    ] {
        cmd.env_remove(var);
    }
    cmd.envs(env.iter().copied()).output().unwrap()
}

#[test]
fn deploy_slurm_array_range_is_its_shard_count() {
    for script in ["deploy/slurm/shards.sbatch", "deploy/slurm/merge.sbatch"] {
        let out = bash(&["-n", script], &[]);
        assert!(
            out.status.success(),
            "bash -n {script}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let script = read("deploy/slurm/shards.sbatch");
    let shards: u32 = shell_assignment(&script, "SHARDS").parse().unwrap();
    let array = script
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .expect("an #SBATCH --array line");
    // `A-B`, optionally throttled (`A-B%M`).
    let range = array.split('%').next().unwrap();
    let (first, last) = range.split_once('-').expect("a range A-B");
    let (first, last): (u32, u32) = (first.parse().unwrap(), last.parse().unwrap());
    assert_eq!(
        (first, last + 1),
        (0, shards),
        "--array={array} must be 0-{} for SHARDS={shards}",
        shards - 1
    );

    // Run as task 1 with `echo` as the CLI: the command it would run.
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR")).join("deploy_slurm");
    let out_dir = tmp.display().to_string();
    let n = shards.to_string();
    let task = |id: &str, count: &str| {
        bash(
            &[
                "deploy/slurm/shards.sbatch",
                &out_dir,
                "datagen",
                "--samples",
                "2",
            ],
            &[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", count),
                ("VANTAGE", "echo"),
            ],
        )
    };
    let out = task("1", &n);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("datagen --samples 2 --shard 1/{shards} --out {out_dir}/shard_1")
    );
    // An array of another size than SHARDS is refused (its shards would not merge).
    let wrong = task("1", &(shards + 1).to_string());
    assert_eq!(wrong.status.code(), Some(2), "{wrong:?}");
    assert!(String::from_utf8_lossy(&wrong.stderr).contains("SHARDS"));

    // The merge reads what the array wrote.
    let merge = bash(
        &["deploy/slurm/merge.sbatch", &out_dir],
        &[("VANTAGE", "echo")],
    );
    assert!(merge.status.success(), "{merge:?}");
    assert_eq!(
        String::from_utf8_lossy(&merge.stdout).trim(),
        format!("merge --out {out_dir}/merged {out_dir}/shard_*")
    );
}

#[test]
fn deploy_dockerfile_copies_what_the_protocols_name() {
    let dockerfile = read("deploy/Dockerfile");
    let stages: Vec<&str> = dockerfile
        .lines()
        .filter(|l| l.starts_with("FROM "))
        .collect();
    assert_eq!(stages.len(), 2, "a build stage and a runtime stage");
    assert!(dockerfile.contains("cargo build --release --locked -p vantage-cli --bin vantage"));
    assert!(
        dockerfile.contains("COPY --from=build /src/target/release/vantage /usr/local/bin/vantage")
    );
    assert!(dockerfile.contains("ENTRYPOINT [\"/usr/local/bin/vantage\"]"));
    let ignored: Vec<String> = read(".dockerignore")
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(String::from)
        .collect();
    for dir in ["target", ".git"] {
        assert!(ignored.iter().any(|l| l == dir), ".dockerignore: {dir}");
    }
    // The runtime stage's copies of repository files, as (source, destination).
    let runtime = dockerfile.rsplit("\nFROM ").next().unwrap();
    let copies: Vec<(&str, &str)> = runtime
        .lines()
        .filter_map(|l| l.strip_prefix("COPY "))
        .filter(|l| !l.starts_with("--from"))
        .map(|l| l.split_once(' ').unwrap())
        .collect();
    let root = fs::canonicalize(repo()).unwrap();
    let copied = |file: &Path| {
        let file = fs::canonicalize(file).unwrap();
        let rel = file.strip_prefix(&root).unwrap().to_str().unwrap();
        copies.iter().any(|(src, _)| {
            src.strip_suffix('/').map_or_else(
                || match src.split_once('*') {
                    Some((dir, ext)) => rel.starts_with(dir) && rel.ends_with(ext),
                    None => rel == *src,
                },
                |dir| rel.starts_with(&format!("{dir}/")),
            )
        })
    };
    // The layout is kept (every copy under one root, at its repository path), so a
    // protocol's relative paths resolve in the image too.
    let roots: Vec<&str> = copies
        .iter()
        .map(|(src, dest)| {
            let src = src.split('*').next().unwrap().trim_end_matches('/');
            dest.trim_end_matches('/')
                .strip_suffix(src)
                .unwrap_or_else(|| panic!("{src} is copied to {dest}"))
        })
        .collect();
    assert!(roots.windows(2).all(|w| w[0] == w[1]), "{copies:?}");
    let mut named = 0;
    for entry in fs::read_dir(repo().join("protocols")).unwrap() {
        let path = entry.unwrap().path();
        assert!(copied(&path), "{} is not in the image", path.display());
        let p = vantage_episode::LoadedProtocol::load(&path).unwrap();
        let dir = path.parent().unwrap();
        let models = p.protocol.reference.iter().flat_map(|r| &r.models);
        let meshes = p.protocol.objects.iter().filter_map(|o| o.mesh.as_ref());
        for file in models.map(|m| &m.path).chain(meshes) {
            let file = fs::canonicalize(dir.join(file)).unwrap();
            assert!(
                copied(&file),
                "{} names {}, which the image lacks",
                path.display(),
                file.display()
            );
            named += 1;
        }
    }
    assert!(named > 0, "the protocols name model files");
}
